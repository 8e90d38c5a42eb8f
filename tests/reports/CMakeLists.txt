afb_add_test(NAME reports_test SOURCES metric_sink_test.cc aggregate_test.cc report_test.cc
             across_tasks_test.cc bench_table_test.cc
             claims_test.cc shared_runs_test.cc
             LIBS afb_reports)
# reads the committed study runs the onsets were measured on
afb_add_test(NAME budget_note_test SOURCES budget_note_test.cc LIBS afb_reports)
target_compile_definitions(budget_note_test PRIVATE AFB_REPO_DIR="${PROJECT_SOURCE_DIR}")
afb_add_test(NAME timing_test SOURCES timing_test.cc LIBS afb_reports)
# the AF-Guide[TT] search the plan-quality table picks (reports/results/planner-quality/choose.py)
add_test(NAME choose_search_test COMMAND /usr/bin/python3
                                         ${CMAKE_CURRENT_SOURCE_DIR}/choose_search_test.py
                                         ${PROJECT_SOURCE_DIR})
set_tests_properties(choose_search_test PROPERTIES LABELS unit TIMEOUT 60)
# a study README's claims table against its report's claims.md (ci/claims_table.py)
add_test(NAME claims_table_test COMMAND /usr/bin/python3
                                        ${CMAKE_CURRENT_SOURCE_DIR}/claims_table_test.py
                                        ${PROJECT_SOURCE_DIR})
set_tests_properties(claims_table_test PROPERTIES LABELS unit TIMEOUT 60)
# reports/results/paper-budget/compare.py against claims.md's row for the same runs (AF-Guide
# against SAC on halfcheetah-medium at 500k: +11.7 [-8.4, +31.9], Welch t)
add_test(NAME compare_runs_test
         COMMAND sh -c "cd '${PROJECT_SOURCE_DIR}/reports/results/paper-budget' && /usr/bin/python3 compare.py 500000 halfcheetah-medium/halfcheetah-medium/af-guide/seed-* -- halfcheetah-medium/halfcheetah-medium/sac/seed-*")
set_tests_properties(compare_runs_test PROPERTIES LABELS unit TIMEOUT 60
                     PASS_REGULAR_EXPRESSION "first - second: \\+11\\.7 \\[-8\\.4, \\+31\\.9\\]")
