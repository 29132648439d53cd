# SAC tests (trainer/sac <-> tests/trainer/sac).
dodont_test(sac_test SOURCES sac_test.cc LIBS dodont::sac LABELS unit trainer)
