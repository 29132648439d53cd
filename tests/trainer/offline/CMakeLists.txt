# Offline dataset tests (trainer/offline <-> tests/trainer/offline).
dodont_test(offline_dataset_test SOURCES dataset_test.cc LIBS dodont::offline dodont::model_writer dodont::checkpoint
            dodont::nn
            LABELS unit trainer)
if(TARGET dodont_train)
  add_test(NAME offline_collect_cli_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:dodont_train>
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(offline_collect_cli_test PROPERTIES LABELS "unit;trainer" TIMEOUT 120)
endif()
