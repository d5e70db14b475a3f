add_library(adfield_cli STATIC tool.cpp)
add_library(adfield::cli ALIAS adfield_cli)
target_link_libraries(adfield_cli PUBLIC adfield::common CLI11::CLI11 spdlog::spdlog)

# The ICP options of diffdrive-sim and icp-localize (a target of its own: the other tools need no
# localization).
add_library(adfield_cli_icp STATIC icp_options.cpp)
add_library(adfield::cli_icp ALIAS adfield_cli_icp)
target_link_libraries(adfield_cli_icp PUBLIC adfield::cli adfield::localization)

# dqn-train's options (LibTorch-free: the configuration and the environment only).
add_library(adfield_cli_dqn STATIC dqn_options.cpp)
add_library(adfield::cli_dqn ALIAS adfield_cli_dqn)
target_link_libraries(adfield_cli_dqn PUBLIC adfield::cli adfield::dqn_config adfield::rl)
