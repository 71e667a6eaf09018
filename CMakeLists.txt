cmake_minimum_required(VERSION 3.25)
project(skinwbc VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the control loop is measured, and Debug numbers mislead.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SKINWBC_BUILD_TESTS "Build unit and integration tests" ON)
option(SKINWBC_BUILD_BENCH "Build benchmarks" ON)

find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Simbody REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tinyxml2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# Warnings apply to our code only; generated and third-party headers are
# included as SYSTEM so they do not drown ours.
set(SKINWBC_WARNINGS -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor)

# Where the executables look for the shipped DDS profile and graphs when run
# from the build tree (overridable with SKINWBC_DDS_PROFILE at run time).
set(SKINWBC_SOURCE_DEPLOY_DIR "${CMAKE_CURRENT_SOURCE_DIR}/deploy")

# All executables in one folder: the launcher finds components next to itself.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_subdirectory(idl)
add_subdirectory(components)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()

if(SKINWBC_BUILD_BENCH OR SKINWBC_BUILD_TESTS)
  add_subdirectory(tests/support)
endif()
if(SKINWBC_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/bench/CMakeLists.txt)
  add_subdirectory(tests/bench)
endif()

if(SKINWBC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
