afb_add_test(NAME datasets_test SOURCES
  offline_dataset_test.cc action_free_view_test.cc window_sampler_test.cc inspect_cache_test.cc
  hdf5_limits_test.cc
  LIBS afb_datasets nlohmann_json::nlohmann_json)
# The env replay check needs the env layer.
afb_add_test(NAME datasets_replay_test SOURCES replay_check_test.cc
  LIBS afb_datasets afb_envs)
# `afbench dataset ...` as a user runs it.
afb_add_test(NAME datasets_cli_test SOURCES dataset_cli_test.cc LIBS afb_datasets)
add_dependencies(datasets_cli_test afbench)
target_compile_definitions(datasets_cli_test PRIVATE AFB_BINARY="$<TARGET_FILE:afbench>")
