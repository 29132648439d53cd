# METRA tests (trainer/metra <-> tests/trainer/metra).
dodont_test(metra_test SOURCES metra_test.cc LIBS dodont::metra LABELS unit trainer)
# Own binary: it replaces malloc to count allocations.
dodont_test(metra_step_allocation_test SOURCES step_allocation_test.cc LIBS dodont::metra
            LABELS unit trainer)
