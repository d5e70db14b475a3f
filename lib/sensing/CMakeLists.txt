add_library(adfield_sensing STATIC formation.cpp)
add_library(adfield::sensing ALIAS adfield_sensing)
target_link_libraries(adfield_sensing PUBLIC adfield::field)
