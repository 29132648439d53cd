# Environment tests (trainer/envs/ <-> tests/trainer/envs/).
set(ENVS_LIBS dodont::envs)
dodont_test(envs_robot_model_test SOURCES robot_model_test.cc LIBS ${ENVS_LIBS}
            LABELS unit trainer)
dodont_test(envs_env_test SOURCES env_test.cc LIBS ${ENVS_LIBS} LABELS unit trainer)
dodont_test(envs_host_layout_test SOURCES host_layout_test.cc LIBS ${ENVS_LIBS} LABELS unit trainer)
dodont_test(envs_rewards_test SOURCES rewards_test.cc LIBS ${ENVS_LIBS} LABELS unit trainer)
# Heap-allocation counting replaces malloc, which the sanitizers also replace.
if(NOT DODONT_SANITIZE)
  dodont_test(envs_allocation_test SOURCES allocation_test.cc LIBS ${ENVS_LIBS} dodont_allocation_counter
              LABELS unit trainer)
endif()
