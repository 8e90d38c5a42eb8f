afb_add_test(NAME suite_test SOURCES tasks_test.cc cli_test.cc LIBS afb_suite afb_reports)
add_dependencies(suite_test afbench)
target_compile_definitions(suite_test PRIVATE AFB_BINARY="$<TARGET_FILE:afbench>")
