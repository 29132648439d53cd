# Instruction network tests (trainer/instruction, trainer/apps/instruction_command.cc).
dodont_test(instruction_net_test SOURCES instruction_net_test.cc LIBS dodont::instruction
            LABELS unit trainer)
if(TARGET dodont_train AND TARGET dodont-render)
  # Bad videos / trajectories: one error line naming the file, non-zero exit, --out untouched.
  add_test(NAME instruction_cli_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:dodont_train>
                   $<TARGET_FILE:dodont-render>)
  set_tests_properties(instruction_cli_test PROPERTIES LABELS "unit;trainer" TIMEOUT 120)
  # Opt-in (minutes): move-right vs move-left point-mass videos, held-out accuracy >= 90 %.
  add_test(NAME instruction_learning_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/learning_test.sh $<TARGET_FILE:dodont_train>
                   $<TARGET_FILE:dodont-render> 1)
  set_tests_properties(instruction_learning_test PROPERTIES LABELS learning TIMEOUT 1800)
endif()
# The pixel scorer in the skills trainer: stored p_hat = rendered score; camera checks.
dodont_test(pixel_skills_test SOURCES pixel_skills_test.cc LIBS dodont::instruction dodont::dodont
            LABELS unit trainer)
if(TARGET dodont_train AND TARGET dodont-render)
  # Opt-in (minutes): cheetah run (scripted gait) vs random actions, held-out accuracy >= 0.85.
  # The same script also runs right-vs-left (TASK argument) for the figures in DESIGN.md.
  add_test(NAME instruction_cheetah_learning_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cheetah_test.sh $<TARGET_FILE:dodont_train>
                   $<TARGET_FILE:dodont-render> run-vs-random 1 8 0.85)
  set_tests_properties(instruction_cheetah_learning_test PROPERTIES LABELS learning TIMEOUT 2400)
endif()
