add_library(adfield_episode_cli STATIC episode_options.cpp episode_option_groups.cpp)
add_library(adfield::episode_cli ALIAS adfield_episode_cli)
find_package(Threads REQUIRED)
target_link_libraries(adfield_episode_cli PUBLIC adfield::episode adfield::rl adfield::cli PRIVATE Threads::Threads)
