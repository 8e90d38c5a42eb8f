afb_add_test(NAME online_test SOURCES online_loop_test.cc LIBS afb_online)
