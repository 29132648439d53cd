# The loader's libFuzzer target (clang only; tests/fuzz/run_fuzz.sh builds and runs it under
# ASan/UBSan for a bounded time with the golden models as the seed corpus).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND DODONT_FUZZ)
  add_executable(model_file_fuzz model_file_fuzz.cc)
  target_link_libraries(model_file_fuzz PRIVATE dodont::runtime)
  target_compile_options(model_file_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(model_file_fuzz PRIVATE -fsanitize=fuzzer)
  # bounded run: 60 s, seeds = the golden models, new inputs kept in the build tree
  set(FUZZ_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/corpus)
  file(MAKE_DIRECTORY ${FUZZ_CORPUS})
  file(GLOB FUZZ_SEEDS ${PROJECT_SOURCE_DIR}/tests/golden/*.ddnt)
  file(COPY ${FUZZ_SEEDS} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/seeds)
  add_test(NAME model_file_fuzz_run
    COMMAND model_file_fuzz -max_total_time=60 -max_len=65536 -timeout=10 -rss_limit_mb=2048
            ${FUZZ_CORPUS} ${CMAKE_CURRENT_BINARY_DIR}/seeds)
  set_tests_properties(model_file_fuzz_run PROPERTIES LABELS "fuzz" TIMEOUT 300)
endif()
