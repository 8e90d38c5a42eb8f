# envs: MuJoCo tasks (halfcheetah, hopper, walker2d, maze2d-*, antmaze-*) behind BatchedEnv.
# The MJCF models in assets/ are embedded into the library at build time, so binaries run from
# any folder; MuJoCo loads them from a virtual file system (envs/model_loader.cc).
set(AFB_ENV_ASSETS halfcheetah.xml hopper.xml walker2d.xml maze2d.xml antmaze.xml)
set(asset_paths "")
foreach(a IN LISTS AFB_ENV_ASSETS)
  list(APPEND asset_paths ${CMAKE_CURRENT_SOURCE_DIR}/assets/${a})
endforeach()
string(REPLACE ";" "|" asset_arg "${AFB_ENV_ASSETS}")
set(embedded_cc ${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cc)
add_custom_command(
  OUTPUT ${embedded_cc}
  COMMAND ${CMAKE_COMMAND} -DOUT=${embedded_cc} -DASSET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/assets
          -DASSETS=${asset_arg} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${asset_paths} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding envs/assets/*.xml"
  VERBATIM)

add_library(afb_envs STATIC
  ${embedded_cc}
  assets.cc
  env.cc
  env_spec.cc
  maze_layout.cc
  model_loader.cc
  tasks/ant_goal.cc
  tasks/antmaze.cc
  tasks/half_cheetah.cc
  tasks/hopper.cc
  tasks/maze2d.cc
  tasks/task.cc
  tasks/walker2d.cc)
target_link_libraries(afb_envs PUBLIC afb_core mujoco::mujoco Eigen3::Eigen OpenMP::OpenMP_CXX)
