add_library(adfield_episode_cli STATIC episode_options.cpp episode_option_groups.cpp)
add_library(adfield::episode_cli ALIAS adfield_episode_cli)
find_package(Threads REQUIRED)
target_link_libraries(adfield_episode_cli PUBLIC adfield::episode adfield::rl adfield::cli PRIVATE Threads::Threads)

# diffdrive-sim's own options and its starts in an arena (a target of its own: episode-run needs
# no robots).
add_library(adfield_hifi_cli STATIC hifi_options.cpp)
add_library(adfield::hifi_cli ALIAS adfield_hifi_cli)
target_link_libraries(adfield_hifi_cli PUBLIC adfield::episode_cli adfield::cli_icp adfield::hifi)
