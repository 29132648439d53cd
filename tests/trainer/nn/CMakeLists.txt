# NN library tests (trainer/nn <-> tests/trainer/nn).
dodont_test(nn_gradient_test SOURCES gradient_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_adam_test SOURCES adam_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_determinism_test SOURCES determinism_test.cc LIBS dodont::nn LABELS unit trainer)
