# Build settings applied once, in one place: warnings, the runtime's language subset, sanitizers, tests.

set(DODONT_WARNINGS -Wall -Wextra -Werror -Wshadow -Wnon-virtual-dtor -Wconversion -Wno-sign-conversion)

# Sanitizers apply to all of our targets when DODONT_SANITIZE is set.
if(DODONT_SANITIZE)
  add_compile_options(-fsanitize=${DODONT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${DODONT_SANITIZE})
endif()

# Coverage instrumentation for libFuzzer on every target of a fuzz build.
if(DODONT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Our own code (not the runtime core): warnings as errors.
function(dodont_target_options target)
  target_compile_options(${target} PRIVATE ${DODONT_WARNINGS})
endfunction()

# The runtime core: no exceptions, no RTTI, no float contraction, warnings as errors.
function(dodont_runtime_library target)
  target_compile_options(${target} PRIVATE ${DODONT_WARNINGS} -fno-exceptions -fno-rtti
                                           -ffp-contract=off -fno-fast-math)
endfunction()

# One line per test: dodont_test(NAME SOURCES a.cc b.cc LIBS x y LABELS unit [ARGS ...]).
function(dodont_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  dodont_target_options(${name})
  add_test(NAME ${name} COMMAND ${name} ${T_ARGS})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "DODONT_SOURCE_DIR=${PROJECT_SOURCE_DIR};DODONT_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()
