# find_package(dodont_runtime) works from an install prefix.
add_test(NAME package_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR}
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(package_test PROPERTIES LABELS "integration" PASS_REGULAR_EXPRESSION "self-test: pass")
# The robot host's binaries cross-compiled for aarch64 and armhf replay the golden log under
# qemu-user, byte for byte (README.md "Deploy on a robot host").
add_test(NAME cross_host_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cross_host_test.sh
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cross)
set_tests_properties(cross_host_test PROPERTIES LABELS "bitexact" TIMEOUT 1200
                     PASS_REGULAR_EXPRESSION "cross_host: pass")
