# Golden models and their per-layer hashes: the bit-exact regression (label bitexact).
add_subdirectory(check)
add_executable(dodont-make-golden make_golden.cc)
target_link_libraries(dodont-make-golden PRIVATE dodont_test_support)
dodont_target_options(dodont-make-golden)

set(GOLDEN_FILES ${CMAKE_CURRENT_SOURCE_DIR}/policy_mlp.ddnt ${CMAKE_CURRENT_SOURCE_DIR}/cnn_scorer.ddnt
                 ${CMAKE_CURRENT_SOURCE_DIR}/every_op.ddnt ${CMAKE_CURRENT_SOURCE_DIR}/policy_mixed.ddnt
                 ${CMAKE_CURRENT_SOURCE_DIR}/policy_blocked.ddnt)
# The writer and builders still produce the committed bytes.
add_test(NAME golden_files_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/files_test.sh
         $<TARGET_FILE:dodont-make-golden> ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/regenerated)
# This build (every kernel set) gives the committed per-layer hashes.
add_test(NAME golden_hash_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compare_hashes.sh
         ${CMAKE_CURRENT_SOURCE_DIR}/expected_hashes.txt $<TARGET_FILE:dodont-golden-check> ${GOLDEN_FILES})
# gcc and clang at -O0 and -O3, aarch64 and armhf under qemu-user: the same hashes.
add_test(NAME bitexact_cross_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bitexact.sh
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/variants)
set_tests_properties(golden_files_test golden_hash_test PROPERTIES LABELS "unit;bitexact")
set_tests_properties(bitexact_cross_test PROPERTIES LABELS "bitexact" TIMEOUT 1500)
