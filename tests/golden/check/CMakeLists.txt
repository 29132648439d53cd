# dodont-golden-check: the runtime-only program the bit-exact checks build for every target.
add_executable(dodont-golden-check golden_check.cc)
target_link_libraries(dodont-golden-check PRIVATE dodont::runtime)
target_include_directories(dodont-golden-check PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
dodont_target_options(dodont-golden-check)

# dodont-kernel-equivalence-check: every optimised kernel set against the reference, without gtest
# (bitexact.sh runs it on the ARM cross builds under qemu-user).
add_executable(dodont-kernel-equivalence-check kernel_equivalence_check.cc)
target_link_libraries(dodont-kernel-equivalence-check PRIVATE dodont::runtime)
target_include_directories(dodont-kernel-equivalence-check PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
dodont_target_options(dodont-kernel-equivalence-check)
if(NOT DODONT_RUNTIME_ONLY)
  add_test(NAME kernel_equivalence_check COMMAND dodont-kernel-equivalence-check)
  set_tests_properties(kernel_equivalence_check PROPERTIES LABELS "unit;bitexact" TIMEOUT 120)
endif()
