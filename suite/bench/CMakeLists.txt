# suite/bench: Google Benchmark binaries (BM_<Area>_<What>), JSON output.

# nn_bench: SAC update and Linear layer throughput (algos/nn, algos/sac).
add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE afb_sac benchmark::benchmark)

# env_bench: BatchedEnv::Step vs a bare mj_step loop, per env family, N envs x threads (envs/).
add_executable(env_bench env_bench.cc)
target_link_libraries(env_bench PRIVATE afb_envs benchmark::benchmark)

# datagen_bench: dataset collectors (datagen/), transitions per second.
add_executable(datagen_bench datagen_bench.cc)
target_link_libraries(datagen_bench PRIVATE afb_datagen benchmark::benchmark)

# planner_bench: AFDT training step and per-env planning latency (algos/planners); PyTorch peer
# in afdt_torch.py.
add_executable(planner_bench planner_bench.cc)
target_link_libraries(planner_bench PRIVATE afb_planners benchmark::benchmark)

# tt_bench: AF-Guide[TT]'s planner (AFTT) training step and planning latency beside AFDT's.
add_executable(tt_bench tt_bench.cc)
target_link_libraries(tt_bench PRIVATE afb_planners benchmark::benchmark)

# benches: every bench binary, for `afbench bench` (the ./afbench launcher builds it with afbench
# when the first argument is "bench"; afbench finds the binaries in <its folder>/bench/).
add_custom_target(benches)
add_dependencies(benches nn_bench env_bench datagen_bench planner_bench tt_bench)
