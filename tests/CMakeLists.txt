# tests/: unit, bit-exact, fuzz, integration and learning tests, each with a ctest label.
find_package(GTest REQUIRED)

add_library(dodont_test_support STATIC support/model_builders.cc)
target_include_directories(dodont_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/runtime)
target_link_libraries(dodont_test_support PUBLIC dodont::model_writer)
dodont_target_options(dodont_test_support)

add_subdirectory(runtime)
add_subdirectory(golden)
add_subdirectory(fuzz)
add_subdirectory(package)
add_subdirectory(tools)

# dodont_vm_test(): tests that run inside the QEMU VM with real SocketCAN (tests/integration/vm/).
include(${CMAKE_CURRENT_SOURCE_DIR}/integration/vm/DodontVm.cmake)

# Folders that land with their issues (firmware_host, trainer, integration).
foreach(dir firmware_host trainer integration simbus)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
