# Environment and the LibTorch-free forward pass; dqn-train's LibTorch code lives in lib/dqn.
add_library(adfield_rl STATIC env.cpp mlp.cpp)
add_library(adfield::rl ALIAS adfield_rl)
target_link_libraries(adfield_rl PUBLIC adfield::planning adfield::io)
