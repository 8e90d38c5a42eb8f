# algos/planners: the Planner interface, AFDT / AF-Imitation (model, trainer, batched
# incremental planner), AFTT, the planner file and cache, the planner kinds, resumable pretraining.
add_library(afb_planners STATIC afdt_planner.cc afdt_trainer.cc planner_cache.cc planner_file.cc
  planner_kinds.cc planner_eval.cc pretrain_state.cc aftt_planner.cc aftt_trainer.cc tt_search.cc)
target_link_libraries(afb_planners PUBLIC afb_nn afb_datasets afb_envs fmt::fmt)
