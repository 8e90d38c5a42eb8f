# suite: the top: budget presets, the runner of one cell, sweeps, the CLI, benchmarks.
add_library(afb_suite STATIC presets.cc)
target_link_libraries(afb_suite PUBLIC afb_datasets afb_planners)

# One (task, method, seed) cell's code path, shared by `afbench run` and `afbench sweep`.
add_library(afb_runner STATIC runner.cc)
target_link_libraries(afb_runner PUBLIC afb_suite afb_datasets afb_online afb_reports)

# `afbench sweep`: manifest, cell state, the local and Slurm backends (sweep/README.md).
add_subdirectory(sweep)

add_executable(afbench
  cli/main.cc
  cli/cmd_list.cc
  cli/cmd_run.cc
  cli/cmd_sweep.cc
  cli/cmd_dataset.cc
  cli/cmd_train.cc
  cli/cmd_report.cc
  cli/cmd_pretrain.cc
  cli/cmd_planner.cc
  cli/cmd_planner_eval.cc
  cli/cmd_behavior.cc
  cli/cmd_bench.cc
  cli/tt_flags.cc)
target_link_libraries(afbench PRIVATE afb_sweep afb_runner afb_suite afb_envs afb_datasets
                                      afb_datagen afb_online afb_planners afb_reports CLI11::CLI11
                                      nlohmann_json::nlohmann_json)

if(AFB_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
