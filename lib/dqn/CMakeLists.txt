# LibTorch stays inside this target: kernels.cpp and lanes.cpp are its only translation units
# including it (ATen).
add_library(adfield_dqn_config STATIC config.cpp)
add_library(adfield::dqn_config ALIAS adfield_dqn_config)
target_link_libraries(adfield_dqn_config PUBLIC adfield::common)

if(ADFIELD_WITH_TORCH)
  add_library(adfield_dqn STATIC trainer.cpp trainer_files.cpp learner.cpp lanes.cpp adam.cpp kernels.cpp)
  add_library(adfield::dqn ALIAS adfield_dqn)
  # The fused Adam pass needs sqrt to vectorise; nothing here reads errno.
  set_source_files_properties(adam.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
  target_link_libraries(adfield_dqn PUBLIC adfield::dqn_config adfield::rl PRIVATE ${TORCH_LIBRARIES} ${DNNL_LIBRARY})
  # Torch's headers do not compile warning-free under -Wpedantic; they are system headers here.
  target_include_directories(adfield_dqn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${DNNL_INCLUDE_DIR})
endif()
