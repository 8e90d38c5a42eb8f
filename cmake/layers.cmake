# The layers of afbench, bottom to top. A target may link only targets of a lower layer, and a
# source file may include only headers of its own target or of a lower layer. afb_check_layers()
# checks the links when CMake configures; the include lines are checked by the test
# `layers_test` (tests/check_layers.py), which reads the same table from the build folder.
#
# Each entry: "<layer> <target> <source path prefix>". A file belongs to the entry with the
# longest matching prefix.
set(AFB_LAYERS
  "0 afb_core core/"
  "1 afb_envs envs/"
  "1 afb_metrics reports/metric_sink"
  "2 afb_datasets datasets/"
  "3 afb_nn algos/nn/"
  "4 afb_sac algos/sac/"
  "4 afb_planners algos/planners/"
  "5 afb_online algos/online/"
  "6 afb_datagen datagen/"
  "7 afb_reports reports/"
  "8 afb_suite suite/presets"
  "9 afb_runner suite/runner"
  "10 afb_sweep suite/sweep/"
  "11 afbench suite/cli/"
  "11 - suite/bench/")

function(afb_check_layers)
  set(table "")
  foreach(entry IN LISTS AFB_LAYERS)
    string(REPLACE " " ";" parts "${entry}")
    list(GET parts 0 layer)
    list(GET parts 1 target)
    set(layer_of_${target} ${layer})
    string(APPEND table "${entry}\n")
  endforeach()
  file(WRITE ${PROJECT_BINARY_DIR}/layers.txt "${table}")
  foreach(entry IN LISTS AFB_LAYERS)
    string(REPLACE " " ";" parts "${entry}")
    list(GET parts 0 layer)
    list(GET parts 1 target)
    if(target STREQUAL "-")
      continue()  # the bench binaries: leaves on top, one target each
    endif()
    get_target_property(links ${target} LINK_LIBRARIES)
    if(NOT links)
      set(links "")
    endif()
    foreach(dep IN LISTS links)
      if(DEFINED layer_of_${dep} AND NOT layer_of_${dep} LESS layer)
        message(FATAL_ERROR "afbench layers: ${target} (layer ${layer}) links ${dep} "
                            "(layer ${layer_of_${dep}}); a target links only lower layers "
                            "(cmake/layers.cmake)")
      endif()
    endforeach()
  endforeach()
  # Every afbench library belongs to a layer.
  afb_library_targets(${PROJECT_SOURCE_DIR} libraries)
  foreach(target IN LISTS libraries)
    if(target MATCHES "^afb_" AND NOT DEFINED layer_of_${target})
      message(FATAL_ERROR "afbench layers: library ${target} has no layer (cmake/layers.cmake)")
    endif()
  endforeach()
endfunction()

# The static libraries defined in `dir` and its subfolders (tests/ aside).
function(afb_library_targets dir out)
  set(found "")
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "STATIC_LIBRARY")
      list(APPEND found ${t})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    if(NOT sub MATCHES "/tests$")
      afb_library_targets(${sub} more)
      list(APPEND found ${more})
    endif()
  endforeach()
  set(${out} ${found} PARENT_SCOPE)
endfunction()
