add_library(adfield_hifi STATIC scan_log.cpp simulated_formation.cpp replay.cpp)
add_library(adfield::hifi ALIAS adfield_hifi)
target_link_libraries(adfield_hifi PUBLIC adfield::localization adfield::sensing adfield::io adfield::episode)
