# The repository explains itself: nothing points outside it, every docs/ citation resolves; and
# it is formatted as its .clang-format says.
add_test(NAME docs_no_outside_refs_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/no_outside_refs.sh
         ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_no_outside_refs_test PROPERTIES LABELS "unit")
# The demo's report.html in headless Chromium: every image and video loads from file://.
add_test(NAME docs_report_html_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report_html_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(docs_report_html_test PROPERTIES LABELS "unit")
# docs/REPRODUCTION.md's tables and figures regenerate from the committed result files.
add_test(NAME docs_repro_report_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/repro_report_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_repro_report_test PROPERTIES LABELS "unit")
# Every C++ file is clang-format clean with the repository's .clang-format.
add_test(NAME clang_format_check COMMAND ${PROJECT_SOURCE_DIR}/tools/scripts/format_check.sh)
set_tests_properties(clang_format_check PROPERTIES LABELS "unit")
