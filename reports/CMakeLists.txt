# reports: metric sinks, aggregation, tables, plots.
