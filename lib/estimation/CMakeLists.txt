add_library(adfield_estimation STATIC kalman.cpp rls.cpp identifier.cpp estimators.cpp spacetime.cpp)
add_library(adfield::estimation ALIAS adfield_estimation)
target_link_libraries(adfield_estimation PUBLIC adfield::sensing)
