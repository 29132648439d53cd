# firmware_host: the robot host (CAN transport, MIT codec, robot profiles, command bridge) and
# dodont-bridge. Links only libc and header-only parsers used at configure time (see DESIGN.md).
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

add_library(dodont_host STATIC
  can/error_frame.cc
  can/socketcan.cc
  can/inproc_bus.cc
  can/candump_log.cc
  protocol/mit/codec.cc
  protocol/body_state/codec.cc
  protocol/body_state/receiver.cc
  profile/profile.cc
  bridge/bridge.cc
  bridge/safety/raw_limits.cc
  bridge/safety/encoder_check.cc
  bridge/setpoint_line.cc)
add_library(dodont::host ALIAS dodont_host)
target_include_directories(dodont_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_host PRIVATE nlohmann_json::nlohmann_json)
dodont_target_options(dodont_host)
# Bit-exact float32 quantisation: no fused multiply-add, no fast-math reassociation.
set_source_files_properties(protocol/mit/codec.cc PROPERTIES COMPILE_OPTIONS
                            "-ffp-contract=off;-fno-fast-math")

# The command-line scaffolding the host programs share (apps/cli.h).
add_library(dodont_host_cli STATIC apps/cli.cc)
target_include_directories(dodont_host_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_host_cli PUBLIC CLI11::CLI11)
dodont_target_options(dodont_host_cli)

add_executable(dodont-bridge apps/dodont_bridge.cc)
target_link_libraries(dodont-bridge PRIVATE dodont::host dodont_host_cli)
dodont_target_options(dodont-bridge)
install(TARGETS dodont-bridge RUNTIME DESTINATION bin)

# Camera frame sources for pixel safety scoring (libc, the kernel's APIs, the runtime's headers).
add_library(dodont_camera STATIC camera/v4l2_camera.cc camera/pixel_convert.cc camera/frame_socket.cc)
add_library(dodont::camera ALIAS dodont_camera)
target_include_directories(dodont_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_camera PRIVATE dodont::runtime)  # its little-endian loads and stores
dodont_target_options(dodont_camera)

# The onboard skill runner: integer path from MIT feedback to MIT commands over the runtime.
add_library(dodont_runner STATIC runner/runner.cc runner/observation_map.cc runner/skill_source.cc
                                 runner/action_map.cc runner/safety_stage.cc runner/pixel_input.cc runner/frame_log.cc runner/graph_io.cc
                                 runner/servo_model.cc runner/replay.cc runner/live.cc)
add_library(dodont::runner ALIAS dodont_runner)
target_include_directories(dodont_runner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_runner PUBLIC dodont::host dodont::runtime dodont::camera
                                     PRIVATE dodont::metadata dodont::file_io)
dodont_target_options(dodont_runner)

add_executable(dodont-run apps/dodont_run.cc)
target_link_libraries(dodont-run PRIVATE dodont::runner dodont_host_cli)
dodont_target_options(dodont-run)
install(TARGETS dodont-run RUNTIME DESTINATION bin)

# The emulated MIT motor firmware and ideal motors on a transport: the far end of the bus for the
# unit tests, dodont-bench-loop and tools/simbus. Never linked into dodont-run or dodont-bridge.
add_library(dodont_emulator STATIC emulator/motor_firmware.cc emulator/ideal_motors.cc)
add_library(dodont::emulator ALIAS dodont_emulator)
target_link_libraries(dodont_emulator PUBLIC dodont::host)
dodont_target_options(dodont_emulator)

# Loop benchmark: run_live against ideal motors next to a bare clock_nanosleep loop (a program
# that prints figures; tests/integration/host runs it on vcan in the VM).
add_executable(dodont-bench-loop bench/dodont_bench_loop.cc)
target_link_libraries(dodont-bench-loop PRIVATE dodont::runner dodont::emulator dodont_host_cli)
dodont_target_options(dodont-bench-loop)
