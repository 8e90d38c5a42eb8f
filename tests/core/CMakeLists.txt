afb_add_test(NAME core_test SOURCES
  error_test.cc rng_test.cc atomic_file_test.cc binary_io_test.cc
  progress_test.cc build_info_test.cc file_lock_test.cc csv_test.cc
  LIBS afb_core)
