afb_add_test(NAME planners_test SOURCES
  afdt_model_test.cc afdt_planner_test.cc afdt_trainer_test.cc planner_file_test.cc
  planner_eval_test.cc
  LIBS afb_planners)
afb_add_test(NAME aftt_test SOURCES
  aftt_model_test.cc aftt_planner_test.cc aftt_trainer_test.cc aftt_golden_test.cc
  LIBS afb_planners)
afb_add_test(NAME pretrain_state_test SOURCES pretrain_state_test.cc LIBS afb_planners)
