# METRA tests (trainer/metra <-> tests/trainer/metra).
dodont_test(metra_test SOURCES metra_test.cc LIBS dodont::metra LABELS unit trainer)
