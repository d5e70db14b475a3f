function(adfield_tool name)
  add_executable(${name} ${name}/main.cpp)
  target_link_libraries(${name} PRIVATE adfield::cli ${ARGN})
endfunction()

adfield_tool(adfield-gen adfield::io adfield::field)
adfield_tool(episode-run adfield::episode)
find_package(Threads REQUIRED)
target_link_libraries(episode-run PRIVATE Threads::Threads)
