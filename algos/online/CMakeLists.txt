# algos/online: the one online loop shared by the five methods, and the evaluation protocol.
add_library(afb_online STATIC checkpoint.cc evaluate.cc methods.cc online_loop.cc
            plan_pipeline.cc run_config.cc run_folder.cc)
target_link_libraries(afb_online PUBLIC afb_sac afb_planners afb_envs afb_datasets afb_metrics
                                        nlohmann_json::nlohmann_json)

# online_speed: loop wall time per method with the phase breakdown (reports/bench/online-speed.md).
add_executable(online_speed speed_main.cc)
target_link_libraries(online_speed PRIVATE afb_online CLI11::CLI11)
