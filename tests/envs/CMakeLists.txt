afb_add_test(NAME envs_test SOURCES
  maze_layout_test.cc model_reference_test.cc env_contract_test.cc env_physics_test.cc
  env_determinism_test.cc
  LIBS afb_envs)
afb_add_test(NAME ant_goal_test SOURCES ant_goal_test.cc LIBS afb_envs)
