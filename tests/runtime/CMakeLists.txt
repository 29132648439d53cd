# Runtime tests (runtime/ ↔ tests/runtime/).
set(RT_LIBS dodont::runtime dodont_test_support)
dodont_test(requantize_test SOURCES requantize_test.cc LIBS ${RT_LIBS} LABELS unit runtime)
dodont_test(model_file_test SOURCES model_file_test.cc LIBS ${RT_LIBS} LABELS unit runtime)
dodont_test(executor_test SOURCES executor_test.cc LIBS ${RT_LIBS} LABELS unit runtime)
dodont_test(writer_test SOURCES writer_test.cc LIBS ${RT_LIBS} LABELS unit runtime)
dodont_test(runner_keys_test SOURCES runner_keys_test.cc
            LIBS ${RT_LIBS} dodont::metadata dodont::model_writer LABELS unit runtime)
# The cases are tests/golden/check/'s harness, shared with dodont-kernel-equivalence-check.
dodont_test(kernel_equivalence_test SOURCES kernel_equivalence_test.cc
            LIBS dodont::runtime dodont_kernel_equivalence LABELS unit bitexact runtime)

# Heap-allocation counting replaces malloc, which the sanitizers also replace.
if(NOT DODONT_SANITIZE)
  dodont_test(allocation_test SOURCES allocation_test.cc LIBS ${RT_LIBS} dodont_allocation_counter
              LABELS unit runtime)
endif()

# The built runtime library: no heap, no libm, no floating-point instructions.
add_test(NAME runtime_symbols_test
  COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:dodont_runtime> -DNM=${CMAKE_NM}
          -DOBJDUMP=${CMAKE_OBJDUMP} -P ${CMAKE_CURRENT_SOURCE_DIR}/runtime_symbols_test.cmake)
set_tests_properties(runtime_symbols_test PROPERTIES LABELS "unit;runtime")
