afb_add_test(NAME sac_test SOURCES sac_test.cc LIBS afb_sac)
