# The repository explains itself: nothing points outside it, every docs/ citation resolves.
add_test(NAME docs_no_outside_refs_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/no_outside_refs.sh
         ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_no_outside_refs_test PROPERTIES LABELS "unit")
