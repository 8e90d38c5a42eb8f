# suite/core: leaf utilities every target may use.
add_library(afb_core STATIC
  atomic_file.cc
  binary_io.cc
  error.cc
  progress.cc
  thread_pool.cc)
target_link_libraries(afb_core PUBLIC afb_options fmt::fmt Threads::Threads)
