# libFuzzer targets (clang only, built with -DDODONT_FUZZ=ON under ASan/UBSan by
# tools/scripts/test.sh): each runs for a bounded time on a seed corpus of the repository's own
# files, new inputs kept in the build tree.
#   model_file_fuzz      the loader, then every graph and self-test of what loads
#   runner_config_fuzz   what loads, configured and stepped by the onboard runner (runner.* keys)
#   profile_fuzz         the robot-profile reader
#   candump_fuzz         the candump log parser of dodont-run --replay
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND DODONT_FUZZ)
  function(dodont_fuzz name seconds)
    cmake_parse_arguments(F "" "" "LIBS;SEEDS" ${ARGN})
    add_executable(${name} ${name}.cc)
    target_link_libraries(${name} PRIVATE ${F_LIBS})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set(corpus ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
    set(seeds ${CMAKE_CURRENT_BINARY_DIR}/${name}_seeds)
    file(MAKE_DIRECTORY ${corpus})
    file(COPY ${F_SEEDS} DESTINATION ${seeds})
    add_test(NAME ${name}_run
             COMMAND ${name} -max_total_time=${seconds} -max_len=65536 -timeout=10
                     -rss_limit_mb=2048 ${corpus} ${seeds})
    set_tests_properties(${name}_run PROPERTIES LABELS "fuzz" TIMEOUT 300)
  endfunction()

  file(GLOB golden_models ${PROJECT_SOURCE_DIR}/tests/golden/*.ddnt)
  file(GLOB runner_models ${PROJECT_SOURCE_DIR}/tests/firmware_host/testdata/*.ddnt)
  file(GLOB profiles ${PROJECT_SOURCE_DIR}/models/profiles/*.json)
  file(GLOB candump_logs ${PROJECT_SOURCE_DIR}/tests/firmware_host/testdata/*.log)
  dodont_fuzz(model_file_fuzz 60 LIBS dodont::runtime SEEDS ${golden_models})
  # regressions/: inputs the fuzzers once crashed on, kept as seeds so they are run every time;
  # seeds/: inputs that reach a path no other seed does (runner_pixel.ddnt: a 16x8 policy with an
  # 8x8 instruction CNN on 16x16 frames, dodont-export synth + quantize)
  dodont_fuzz(runner_config_fuzz 60 LIBS dodont_runner
              SEEDS ${runner_models} ${golden_models}
                    ${CMAKE_CURRENT_SOURCE_DIR}/seeds/runner_pixel.ddnt
                    ${CMAKE_CURRENT_SOURCE_DIR}/regressions/runner_config_servo_ctrl_overflow
                    ${CMAKE_CURRENT_SOURCE_DIR}/regressions/runner_config_servo_torque_nan)
  target_compile_definitions(runner_config_fuzz PRIVATE
    DODONT_FUZZ_PROFILE="${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json")
  dodont_fuzz(profile_fuzz 30 LIBS dodont::host
              SEEDS ${profiles} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/profile_key_with_newline.json)
  dodont_fuzz(candump_fuzz 30 LIBS dodont::host SEEDS ${candump_logs})
endif()
