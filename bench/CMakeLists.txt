add_executable(bench-field field/bench_field.cpp)
target_link_libraries(bench-field PRIVATE adfield::field)
