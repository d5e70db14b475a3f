add_library(adfield_planning STATIC planner.cpp detector.cpp destination.cpp full_planner.cpp)
add_library(adfield::planning ALIAS adfield_planning)
target_link_libraries(adfield_planning PUBLIC adfield::estimation)
