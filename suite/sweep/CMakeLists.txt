# sweep: `afbench sweep` below its command line: the manifest of a sweep folder, the state of its
# cells, the local and Slurm backends, and the cell and pretraining units of work they run.
add_library(afb_sweep STATIC cell.cc local.cc manifest.cc slurm.cc state.cc submit.cc util.cc)
target_link_libraries(afb_sweep PUBLIC afb_runner afb_suite afb_online afb_datasets afb_core
                                       nlohmann_json::nlohmann_json PRIVATE afb_reports)
