# afbench: a GPU-free C++ benchmark suite for action-free offline-to-online RL.
cmake_minimum_required(VERSION 3.25)
project(afbench VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(AFB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AFB_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(AFB_NATIVE "Compile for this machine's CPU (-march=native)" ON)
option(AFB_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

# --- dependencies (all from Debian's packages; ci/install_deps.sh installs them) ---
find_package(mujoco REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(OpenMP REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)

# --- common compile settings, as an interface target every afbench target links ---
add_library(afb_options INTERFACE)
target_compile_options(afb_options INTERFACE -Wall -Wextra -Wno-unused-parameter)
# GCC 12 reports -Wmaybe-uninitialized inside avx512fintrin.h for Eigen's packet code (a known
# false positive: the masked intrinsics' pass-through operand); it drowns real warnings.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(afb_options INTERFACE -Wno-maybe-uninitialized)
endif()
target_include_directories(afb_options INTERFACE ${PROJECT_SOURCE_DIR})
if(AFB_NATIVE)
  target_compile_options(afb_options INTERFACE -march=native)
endif()
if(AFB_SANITIZE)
  target_compile_options(afb_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                               -fno-sanitize-recover=undefined)
  target_link_options(afb_options INTERFACE -fsanitize=address,undefined)
endif()
# Eigen: no silent allocation in hot paths is checked in tests; keep asserts in debug only.
# EIGEN_DONT_PARALLELIZE: Eigen must never start OpenMP teams of its own inside a product.
# afbench spreads work over threads itself (whole networks, shards, env groups); with -fopenmp
# in the flags (the envs and algos/nn link OpenMP) Eigen would otherwise split every large GEMM
# over all cores from inside those threads, oversubscribing the machine (AFDT training at 2
# threads fell from 12.8 to 0.5 steps/s).
target_compile_definitions(afb_options INTERFACE AFB_VERSION="${PROJECT_VERSION}"
                                                 AFB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 EIGEN_DONT_PARALLELIZE)

add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(datasets)
add_subdirectory(algos)
add_subdirectory(datagen)
add_subdirectory(reports)
add_subdirectory(suite)

include(cmake/layers.cmake)
afb_check_layers()

if(AFB_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
