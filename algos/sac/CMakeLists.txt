#algos / sac : replay buffer and the SAC agent(plain, guided critic, reward - sum).
add_library(afb_sac STATIC replay_buffer.cc sac.cc)
    target_link_libraries(afb_sac PUBLIC afb_nn Threads::Threads)
