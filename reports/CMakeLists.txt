# reports: comparison reports over run folders (reading them, statistics across seeds, the
# Markdown files, the SVG plots) and the timing table of `afbench bench`.
add_library(afb_reports STATIC aggregate.cc run_folders.cc report_common.cc summary.cc timing.cc
            claims.cc across_tasks.cc plots.cc budget_note.cc report.cc shared_runs.cc
            bench_table.cc)
target_link_libraries(afb_reports PUBLIC afb_metrics afb_datasets PRIVATE afb_envs nlohmann_json::nlohmann_json)

# The metric sink runs write through (progress.csv, events.log): low, beside envs, so the online
# loop can write metrics without depending on report rendering.
add_library(afb_metrics STATIC metric_sink.cc)
target_link_libraries(afb_metrics PUBLIC afb_core)
