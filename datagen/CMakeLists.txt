# datagen: dataset generation by the D4RL recipes: maze2d waypoint controller; behavior
# policies (SAC through the online loop), batched policy rollouts and the locomotion recipe.
add_library(afb_datagen STATIC maze2d_controller.cc maze2d_recipe.cc
  behavior_train.cc policy_rollout.cc locomotion_recipe.cc dataset_report.cc)
target_link_libraries(afb_datagen PUBLIC afb_datasets afb_envs afb_online afb_sac
  nlohmann_json::nlohmann_json)
# antmaze: D4RL's waypoint driver + the ant-goal reacher (antmaze_recipe.h).
target_sources(afb_datagen PRIVATE antmaze_waypoints.cc antmaze_recipe.cc)
