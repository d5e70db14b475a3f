# LibTorch stays inside this target: trainer.cpp is its only translation unit including torch.
add_library(adfield_dqn_config STATIC config.cpp)
add_library(adfield::dqn_config ALIAS adfield_dqn_config)
target_link_libraries(adfield_dqn_config PUBLIC adfield::common)

if(ADFIELD_WITH_TORCH)
  add_library(adfield_dqn STATIC trainer.cpp)
  add_library(adfield::dqn ALIAS adfield_dqn)
  target_link_libraries(adfield_dqn PUBLIC adfield::dqn_config adfield::rl PRIVATE ${TORCH_LIBRARIES})
  # Torch's headers do not compile warning-free under -Wpedantic; they are system headers here.
  target_include_directories(adfield_dqn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
endif()
