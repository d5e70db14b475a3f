add_library(adfield_robots STATIC arena.cpp diffdrive.cpp lidar.cpp wall_grid.cpp)
add_library(adfield::robots ALIAS adfield_robots)
target_link_libraries(adfield_robots PUBLIC adfield::common Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus)
# The default arena, built in: configs/arena-default.toml's text as a string constant.
file(READ ${PROJECT_SOURCE_DIR}/configs/arena-default.toml ADFIELD_DEFAULT_ARENA)
configure_file(default_arena.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_arena.cpp @ONLY)
target_sources(adfield_robots PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/default_arena.cpp)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/arena-default.toml)
