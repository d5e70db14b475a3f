add_library(adfield_field STATIC types.cpp solver.cpp initial.cpp field_config.cpp)
add_library(adfield::field ALIAS adfield_field)
target_link_libraries(adfield_field PUBLIC adfield::common Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus)
