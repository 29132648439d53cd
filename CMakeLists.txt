# dodont: from Do's and Don'ts videos to learned skills on a robot's CAN bus.
cmake_minimum_required(VERSION 3.25)
project(dodont VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every executable lands in <build>/bin, every library in <build>/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(DODONT_BUILD_TESTS "Build the test suite" ON)
option(DODONT_BUILD_TOOLS "Build the command-line tools" ON)
option(DODONT_BUILD_BENCH "Build benchmarks (needs Eigen and XNNPACK)" OFF)
option(DODONT_FUZZ "Build the loader fuzz target (clang only)" OFF)
option(DODONT_RUNTIME_ONLY "Build only runtime/ (cross builds, embedded targets)" OFF)
set(DODONT_SANITIZE "" CACHE STRING "Sanitizers for our code, e.g. address,undefined")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(DodontTargets)

add_subdirectory(runtime)
if(NOT DODONT_RUNTIME_ONLY)
  add_subdirectory(models)
  add_subdirectory(trainer)
  add_subdirectory(firmware_host)
  if(DODONT_BUILD_TOOLS)
    add_subdirectory(tools)
  endif()
endif()
if(DODONT_RUNTIME_ONLY)
  add_subdirectory(tests/golden/check)  # the bit-exact checker, for cross builds
elseif(DODONT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
