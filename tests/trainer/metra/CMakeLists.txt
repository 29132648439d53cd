# METRA tests (trainer/metra <-> tests/trainer/metra).
dodont_test(metra_test SOURCES metra_test.cc LIBS dodont::metra LABELS unit trainer)
# Own binary: it replaces malloc to count allocations.
if(NOT DODONT_SANITIZE)  # the sanitizers replace malloc themselves
  dodont_test(metra_step_allocation_test SOURCES step_allocation_test.cc LIBS dodont::metra
              dodont_allocation_counter LABELS unit trainer)
endif()
