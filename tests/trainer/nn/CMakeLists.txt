# NN library tests (trainer/nn <-> tests/trainer/nn).
dodont_test(nn_gradient_test SOURCES gradient_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_adam_test SOURCES adam_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_determinism_test SOURCES determinism_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_learning_test SOURCES learning_test.cc LIBS dodont::nn LABELS unit trainer)
dodont_test(nn_checkpoint_test SOURCES checkpoint_test.cc LIBS dodont::nn LABELS unit trainer)
# Heap-allocation counting replaces malloc, which the sanitizers also replace.
if(NOT DODONT_SANITIZE)
  dodont_test(nn_allocation_test SOURCES allocation_test.cc LIBS dodont::nn dodont_allocation_counter
              LABELS unit trainer)
endif()
