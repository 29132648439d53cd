# tests/simbus: the simulated motor bus: the bus itself (unit; its firmware is tested in
# tests/firmware_host/motor_firmware_test.cc) and closed loops with the command bridge over the
# in-process bus (integration).
dodont_test(simbus_test SOURCES simbus_test.cc LIBS dodont::simbus LABELS unit simbus)
dodont_test(simbus_bridge_closed_loop_test SOURCES bridge_closed_loop_test.cc
            LIBS dodont::simbus LABELS integration simbus)
dodont_test(simbus_runner_live_loop_test SOURCES runner_live_loop_test.cc
            LIBS dodont::simbus dodont::runner dodont_runner_models LABELS integration simbus)
dodont_test(simbus_return_gap_test SOURCES return_gap_test.cc LIBS dodont_simbus_compare
            LABELS integration simbus)
if(TARGET dodont_simbus_video)
  # Through the plugin, as dodont-simbus --video runs it; OpenCV only to read the file back.
  dodont_test(simbus_video_test SOURCES video_test.cc LIBS dodont::simbus dodont::video
              LABELS unit simbus)
  add_dependencies(simbus_video_test dodont_simbus_video)
endif()
dodont_test(simbus_body_node_test SOURCES body_node_test.cc LIBS dodont::simbus
            LABELS unit simbus)
if(TARGET dodont_simbus_camera)
  # The instruction network on the bus: frames from a simulated camera, scored by the runner.
  dodont_test(simbus_pixel_safety_test SOURCES pixel_safety_test.cc
              LIBS dodont_simbus_compare dodont_simbus_camera LABELS integration simbus)
endif()
dodont_test(simbus_trained_gap_test SOURCES trained_gap_test.cc LIBS dodont_simbus_compare
            LABELS integration simbus)
if(TARGET dodont-simbus-compare)
  add_test(NAME simbus_compare_cli_test
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/compare_cli_test.sh
                   $<TARGET_FILE:dodont-simbus-compare>
                   ${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json)
  set_tests_properties(simbus_compare_cli_test PROPERTIES LABELS "integration;simbus" TIMEOUT 120)
endif()
# The host-side servos (runner.action_mode servo) against MuJoCo's actuators.
dodont_test(simbus_servo_model_test SOURCES servo_model_test.cc
            LIBS dodont_simbus_compare dodont::runner dodont::dodont LABELS unit simbus)
if(NOT DODONT_SANITIZE)  # the sanitizers replace malloc themselves
  target_compile_definitions(simbus_servo_model_test PRIVATE DODONT_COUNT_ALLOCATIONS)
  target_link_libraries(simbus_servo_model_test PRIVATE dodont_allocation_counter)
endif()
