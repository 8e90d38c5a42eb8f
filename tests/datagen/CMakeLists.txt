afb_add_test(NAME datagen_test SOURCES maze2d_recipe_test.cc LIBS afb_datagen)
afb_add_test(NAME antmaze_recipe_test SOURCES antmaze_recipe_test.cc LIBS afb_datagen)
# Behavior policies, rollouts and the locomotion recipe; the CLI as a user runs it.
afb_add_test(NAME locomotion_recipe_test SOURCES locomotion_recipe_test.cc
  LIBS afb_datagen nlohmann_json::nlohmann_json)
afb_add_test(NAME locomotion_cli_test SOURCES locomotion_cli_test.cc LIBS afb_datasets)
add_dependencies(locomotion_cli_test afbench)
target_compile_definitions(locomotion_cli_test PRIVATE AFB_BINARY="$<TARGET_FILE:afbench>")
