# tests/firmware_host: robot host unit tests over the in-process bus (real SocketCAN runs in the VM).
dodont_test(mit_codec_test SOURCES mit_codec_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(body_state_receiver_test SOURCES body_state_receiver_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(body_state_codec_test SOURCES body_state_codec_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(candump_log_test SOURCES candump_log_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(can_transport_test SOURCES can_transport_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(profile_test SOURCES profile_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(limiter_test SOURCES limiter_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(bridge_test SOURCES bridge_test.cc LIBS dodont::host dodont::emulator
            LABELS unit firmware_host)
# The emulated MIT motor firmware and the ideal motors (firmware_host/emulator/).
dodont_test(motor_firmware_test SOURCES motor_firmware_test.cc LIBS dodont::emulator
            LABELS unit firmware_host)
dodont_test(setpoint_line_test SOURCES setpoint_line_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(dodont_bridge_cli_test SOURCES dodont_bridge_cli_test.cc LIBS dodont::host
            LABELS unit firmware_host)
add_dependencies(dodont_bridge_cli_test dodont-bridge dodont-run)

dodont_test(bridge_safety_test SOURCES bridge_safety_test.cc LIBS dodont::host
            LABELS unit firmware_host)

# Camera frames (firmware_host/camera/); real V4L2 capture runs in the VM (tests/integration/camera).
dodont_test(pixel_convert_test SOURCES pixel_convert_test.cc LIBS dodont::camera
            LABELS unit firmware_host)
dodont_test(v4l2_camera_test SOURCES v4l2_camera_test.cc LIBS dodont::camera
            LABELS unit firmware_host)

# Onboard skill runner (firmware_host/runner/).
add_library(dodont_runner_models STATIC runner_models.cc)
target_include_directories(dodont_runner_models PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_runner_models PUBLIC dodont_test_support)
dodont_target_options(dodont_runner_models)
add_executable(runner_golden_gen runner_golden_gen.cc)
target_link_libraries(runner_golden_gen PRIVATE dodont_runner_models dodont::host)
dodont_target_options(runner_golden_gen)
dodont_test(runner_test SOURCES runner_test.cc
            LIBS dodont::runner dodont::emulator dodont_runner_models
            LABELS unit firmware_host bitexact)
add_dependencies(runner_test dodont-run)
dodont_test(runner_stages_test SOURCES runner_stages_test.cc LIBS dodont::runner dodont_runner_models
            LABELS unit firmware_host bitexact)
dodont_test(pixel_safety_test SOURCES pixel_safety_test.cc LIBS dodont::runner dodont_runner_models
            LABELS unit firmware_host)
if(NOT DODONT_SANITIZE)  # the sanitizers replace malloc themselves
  foreach(t runner_test runner_stages_test pixel_safety_test pixel_convert_test)
    target_compile_definitions(${t} PRIVATE DODONT_COUNT_ALLOCATIONS)
    target_link_libraries(${t} PRIVATE dodont_allocation_counter)
  endforeach()
endif()

# The profiles' body_state fields against the trainer's observation names (needs trainer/envs).
if(TARGET dodont_envs)
  dodont_test(profile_trainer_layout_test SOURCES profile_trainer_layout_test.cc
              LIBS dodont::host dodont::envs LABELS unit firmware_host)
endif()

# The camera conversion against the trainer's crop and OpenCV INTER_AREA (needs trainer/video).
if(TARGET dodont_video)
  dodont_test(pixel_convert_opencv_test SOURCES pixel_convert_opencv_test.cc
              LIBS dodont::camera dodont::video LABELS unit firmware_host)
endif()
