add_library(adfield_robots STATIC arena.cpp diffdrive.cpp lidar.cpp)
add_library(adfield::robots ALIAS adfield_robots)
target_link_libraries(adfield_robots PUBLIC adfield::common Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus)
