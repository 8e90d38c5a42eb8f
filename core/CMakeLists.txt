# core: leaf utilities every target may use (errors, files, binary I/O, rng, progress, stop
# signals, file locks, the build's commit and machine description).
add_library(afb_core STATIC
  atomic_file.cc
  binary_io.cc
  build_info.cc
  error.cc
  file_lock.cc
  progress.cc
  provenance.cc
  stop_signals.cc)
target_link_libraries(afb_core PUBLIC afb_options fmt::fmt Threads::Threads)

# The source commit, captured at every build into a generated header (build_info.h).
set(AFB_BUILD_COMMIT_H ${CMAKE_CURRENT_BINARY_DIR}/generated/afb_build_commit.h)
add_custom_target(afb_build_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${AFB_BUILD_COMMIT_H}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build_commit.cmake
  BYPRODUCTS ${AFB_BUILD_COMMIT_H}
  COMMENT "source commit"
  VERBATIM)
add_dependencies(afb_core afb_build_commit)
target_include_directories(afb_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
