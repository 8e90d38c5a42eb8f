afb_add_test(NAME planners_test SOURCES
  afdt_model_test.cc afdt_planner_test.cc afdt_trainer_test.cc
  LIBS afb_planners)
