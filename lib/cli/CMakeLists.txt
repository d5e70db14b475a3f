add_library(adfield_cli STATIC tool.cpp)
add_library(adfield::cli ALIAS adfield_cli)
target_link_libraries(adfield_cli PUBLIC adfield::common CLI11::CLI11 spdlog::spdlog)
