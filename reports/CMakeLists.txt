# reports: metric sinks, aggregation across seeds, Markdown tables, SVG learning curves.
add_library(afb_reports STATIC metric_sink.cc aggregate.cc)
target_link_libraries(afb_reports PUBLIC afb_core)
