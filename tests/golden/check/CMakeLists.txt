# dodont-golden-check: the runtime-only program the bit-exact checks build for every target.
add_executable(dodont-golden-check golden_check.cc)
target_link_libraries(dodont-golden-check PRIVATE dodont::runtime dodont::file_io)
target_include_directories(dodont-golden-check PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
dodont_target_options(dodont-golden-check)

# The kernel-equivalence harness: every case comparing the optimised kernel sets with the
# reference, for the program below and tests/runtime/kernel_equivalence_test. Runtime alone, so
# the cross builds (DODONT_RUNTIME_ONLY) have it.
add_library(dodont_kernel_equivalence STATIC kernel_equivalence.cc)
target_link_libraries(dodont_kernel_equivalence PUBLIC dodont::runtime)
target_include_directories(dodont_kernel_equivalence PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                            ${PROJECT_SOURCE_DIR}/runtime)
dodont_target_options(dodont_kernel_equivalence)

# dodont-kernel-equivalence-check: the harness without gtest (bitexact.sh runs it on the ARM cross
# builds under qemu-user).
add_executable(dodont-kernel-equivalence-check kernel_equivalence_check.cc)
target_link_libraries(dodont-kernel-equivalence-check PRIVATE dodont_kernel_equivalence)
dodont_target_options(dodont-kernel-equivalence-check)
if(NOT DODONT_RUNTIME_ONLY)
  add_test(NAME kernel_equivalence_check COMMAND dodont-kernel-equivalence-check)
  set_tests_properties(kernel_equivalence_check PROPERTIES LABELS "unit;bitexact" TIMEOUT 120)
endif()
