afb_add_test(NAME reports_test SOURCES metric_sink_test.cc aggregate_test.cc report_test.cc
             across_tasks_test.cc bench_table_test.cc
             LIBS afb_reports)
