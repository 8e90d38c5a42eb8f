# datasets/gen: dataset generation by the D4RL recipes (maze2d waypoint controller so far).
add_library(afb_datagen STATIC maze2d_controller.cc maze2d_recipe.cc)
target_link_libraries(afb_datagen PUBLIC afb_datasets afb_envs afb_suite)
