# tools/simbus/: the simulated motor bus (MuJoCo model + emulated MIT motor firmware of
# firmware_host/emulator/) and dodont-simbus. Links MuJoCo through dodont::envs: never part of the
# robot-host binaries.
add_library(dodont_simbus STATIC faults.cc body_node.cc command_check.cc sim_model.cc simbus.cc
            video_plugin_loader.cc)
add_library(dodont::simbus ALIAS dodont_simbus)
target_include_directories(dodont_simbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_simbus PUBLIC dodont::host dodont::emulator dodont::envs ${CMAKE_DL_LIBS})
dodont_target_options(dodont_simbus)

add_executable(dodont-simbus dodont_simbus.cc)
target_link_libraries(dodont-simbus PRIVATE dodont::simbus CLI11::CLI11)
# --video needs the trainer's renderer and video writer. They live in a plugin that dodont-simbus
# opens only for --video (lib/dodont/ next to bin/), so the binary itself links neither EGL nor
# OpenCV (the SocketCAN test VM copies its shared libraries). Without them the flag says so.
if(TARGET dodont_render AND TARGET dodont_video)
  add_library(dodont_simbus_video_core STATIC video_recorder.cc)
  target_include_directories(dodont_simbus_video_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(dodont_simbus_video_core PUBLIC dodont::render dodont::video)
  dodont_target_options(dodont_simbus_video_core)
  add_library(dodont_simbus_video MODULE video_plugin.cc)
  target_link_libraries(dodont_simbus_video PRIVATE dodont_simbus_video_core)
  set_target_properties(dodont_simbus_video PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                                                       ${PROJECT_BINARY_DIR}/lib/dodont)
  dodont_target_options(dodont_simbus_video)
  install(TARGETS dodont_simbus_video LIBRARY DESTINATION lib/dodont)
  add_dependencies(dodont-simbus dodont_simbus_video)
  target_compile_definitions(dodont-simbus PRIVATE DODONT_SIMBUS_VIDEO=1)
  # A camera on the simulated robot for pixel safety scoring (the closed-loop tests).
  add_library(dodont_simbus_camera STATIC sim_camera.cc)
  target_include_directories(dodont_simbus_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(dodont_simbus_camera PUBLIC dodont::render dodont::instruction dodont::camera)
  dodont_target_options(dodont_simbus_camera)
else()
  target_compile_definitions(dodont-simbus PRIVATE DODONT_SIMBUS_VIDEO=0)
endif()
dodont_target_options(dodont-simbus)
install(TARGETS dodont-simbus RUNTIME DESTINATION bin)

# The bus-vs-trainer return comparison: the runner's live loop and the exporter on one side, the
# trainer's env on the other.
add_library(dodont_simbus_compare STATIC return_gap.cc)
target_include_directories(dodont_simbus_compare PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_simbus_compare PUBLIC dodont::simbus dodont::runner dodont_export
                      PRIVATE dodont::file_io)
dodont_target_options(dodont_simbus_compare)
add_executable(dodont-simbus-compare dodont_simbus_compare.cc)
target_link_libraries(dodont-simbus-compare PRIVATE dodont_simbus_compare CLI11::CLI11)
dodont_target_options(dodont-simbus-compare)
install(TARGETS dodont-simbus-compare RUNTIME DESTINATION bin)

# Real-time figures outside lockstep against raw mj_step (a benchmark program, not a test).
find_package(Threads REQUIRED)
add_executable(dodont_simbus_bench bench/realtime_bench.cc)
target_link_libraries(dodont_simbus_bench PRIVATE dodont::simbus Threads::Threads)
dodont_target_options(dodont_simbus_bench)
