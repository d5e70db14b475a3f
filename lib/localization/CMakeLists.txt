add_library(adfield_localization STATIC icp.cpp localizer.cpp trajectory_error.cpp)
add_library(adfield::localization ALIAS adfield_localization)
target_link_libraries(adfield_localization PUBLIC adfield::robots)
