add_executable(bench-field field/bench_field.cpp)
target_link_libraries(bench-field PRIVATE adfield::field)
add_executable(bench-episode episode/bench_episode.cpp)
target_link_libraries(bench-episode PRIVATE adfield::episode)
