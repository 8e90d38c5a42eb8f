# reports: metric sinks, aggregation across seeds, Markdown tables, SVG learning curves and maze
# trajectory plots, comparison reports over run folders.
add_library(afb_reports STATIC metric_sink.cc aggregate.cc provenance.cc report.cc bench_table.cc)
target_link_libraries(afb_reports PUBLIC afb_core PRIVATE afb_envs nlohmann_json::nlohmann_json)
