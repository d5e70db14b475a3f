add_library(adfield_episode STATIC episode.cpp episode_loop.cpp window_rows.cpp map_scores.cpp smoother_map.cpp marginal_gate.cpp episode_file.cpp metrics.cpp eval_report.cpp comparison.cpp comparison_io.cpp)
add_library(adfield::episode ALIAS adfield_episode)
target_link_libraries(adfield_episode PUBLIC adfield::planning adfield::recon adfield::estimation adfield::io)
