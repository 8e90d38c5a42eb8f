afb_add_test(NAME online_test SOURCES online_loop_test.cc LIBS afb_online)
afb_add_test(NAME guided_test SOURCES guided_test.cc LIBS afb_online afb_datagen)
afb_add_test(NAME guided_tt_test SOURCES guided_tt_test.cc LIBS afb_online afb_datagen LABELS long)
afb_add_test(NAME tt_search_test SOURCES tt_search_test.cc LIBS afb_online afb_datagen afb_suite)
