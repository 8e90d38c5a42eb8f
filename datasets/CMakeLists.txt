# datasets: HDF5 I/O in D4RL's layout, OfflineDataset and its action-free view, training
# windows, the dataset cache, inspection and validation (with the env replay check, hence
# afb_envs), and the task registry (tasks.h: a task is a D4RL dataset on an env). The
# generators (D4RL recipes) are a layer of their own above algos/: datagen/.
add_library(afb_datasets STATIC
  action_free_view.cc
  cache.cc
  hdf5_file.cc
  inspect.cc
  offline_dataset.cc
  random_walk.cc
  replay_check.cc
  tasks.cc
  window_sampler.cc)
target_link_libraries(afb_datasets
  PUBLIC afb_core hdf5::hdf5
  PRIVATE afb_envs nlohmann_json::nlohmann_json)
