# find_package(dodont_runtime) works from an install prefix.
add_test(NAME package_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR}
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(package_test PROPERTIES LABELS "integration" PASS_REGULAR_EXPRESSION "self-test: pass")
