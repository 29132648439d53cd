# tests/: unit, bit-exact, fuzz, integration and learning tests, each with a ctest label.
find_package(GTest REQUIRED)

add_library(dodont_test_support STATIC support/model_builders.cc)
target_include_directories(dodont_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/runtime)
target_link_libraries(dodont_test_support PUBLIC dodont::model_writer)
dodont_target_options(dodont_test_support)

# The counting allocator of the allocation tests (an object library, so its malloc always links).
add_library(dodont_allocation_counter OBJECT support/allocation_counter.cc)
target_include_directories(dodont_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
dodont_target_options(dodont_allocation_counter)

add_subdirectory(runtime)
add_subdirectory(golden)
add_subdirectory(fuzz)
add_subdirectory(package)
add_subdirectory(docs)

# dodont_vm_test(): tests that run inside the QEMU VM with real SocketCAN (tests/integration/vm/).
include(${CMAKE_CURRENT_SOURCE_DIR}/integration/vm/DodontVm.cmake)

# Trainer and tool tests only when those are built (DODONT_BUILD_TRAINER, DODONT_BUILD_TOOLS); a
# folder listed here is required: one that is missing stops the configure instead of dropping
# its tests without a word.
set(DODONT_TEST_DIRS firmware_host integration)
if(DODONT_BUILD_TRAINER)
  list(APPEND DODONT_TEST_DIRS trainer)
  if(DODONT_BUILD_TOOLS)
    list(APPEND DODONT_TEST_DIRS tools simbus)
  endif()
endif()
foreach(dir ${DODONT_TEST_DIRS})
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    message(FATAL_ERROR "tests/${dir}/CMakeLists.txt is missing: the test folder tests/${dir} "
                        "is part of this build and its tests would silently not run")
  endif()
  add_subdirectory(${dir})
endforeach()
