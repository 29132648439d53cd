# DoDont tests (trainer/dodont <-> tests/trainer/dodont).
dodont_test(dodont_test SOURCES dodont_test.cc LIBS dodont::dodont dodont::metadata LABELS unit trainer)
if(TARGET dodont_train)
  add_test(NAME dodont_train_cli_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:dodont_train>)
  set_tests_properties(dodont_train_cli_test PROPERTIES LABELS "unit;trainer" TIMEOUT 180)
  # Opt-in (minutes): METRA beats a random policy on coverage; DoDont stays on the safe side.
  dodont_test(dodont_learning_test SOURCES learning_test.cc LIBS dodont::dodont LABELS learning
              TIMEOUT 3600)
endif()
