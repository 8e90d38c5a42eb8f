# envs: placeholder until the env layer lands.
add_library(afb_envs INTERFACE)
