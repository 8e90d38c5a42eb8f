# tests: GoogleTest through CTest, mirroring the source tree. One line per test binary:
#   afb_add_test(NAME <name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>])
# Label "long" marks checks kept out of the default run (ci/test.sh excludes it).
include(GoogleTest)

function(afb_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} afb_test_main)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  # One label per test: gtest_discover_tests splits a list-valued LABELS property, so a test is
  # either "unit" (the default run) or the single label it was given ("long").
  if(T_LABELS)
    list(JOIN T_LABELS "_" labels)
  else()
    set(labels unit)
  endif()
  gtest_discover_tests(${T_NAME}
    DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES LABELS "${labels}" TIMEOUT ${T_TIMEOUT}
               ENVIRONMENT "AFB_TESTDATA=${CMAKE_CURRENT_SOURCE_DIR}/testdata")
endfunction()

# Shared main: configures malloc like the CLI does.
add_library(afb_test_main STATIC test_main.cc)
target_link_libraries(afb_test_main PUBLIC afb_core GTest::gtest GTest::gmock)

add_subdirectory(core)
foreach(dir envs algos datasets datagen reports suite)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# Layers run one way (cmake/layers.cmake): CMake checks the links when it configures; these
# check the include lines, and that the check itself finds an upward include.
add_test(NAME layers_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py
                                  ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/layers.txt)
add_test(NAME layers_self_test COMMAND /usr/bin/python3
                                       ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test
                                       ${PROJECT_BINARY_DIR}/layers.txt)
set_tests_properties(layers_test layers_self_test PROPERTIES LABELS unit TIMEOUT 60)
