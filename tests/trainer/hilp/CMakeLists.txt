# HILP tests (trainer/hilp <-> tests/trainer/hilp).
dodont_test(hilp_hilbert_value_test SOURCES hilbert_value_test.cc LIBS dodont::hilp LABELS unit trainer)
