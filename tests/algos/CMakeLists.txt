# tests/algos: one subdirectory per algos/ library.
foreach(dir nn sac planners online)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
