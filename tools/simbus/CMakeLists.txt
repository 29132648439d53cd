# tools/simbus/: the simulated motor bus (MuJoCo model + emulated MIT motor firmware) and
# dodont-simbus. Links MuJoCo through dodont::envs: never part of the robot-host binaries.
add_library(dodont_simbus STATIC firmware.cc faults.cc command_check.cc sim_model.cc simbus.cc)
add_library(dodont::simbus ALIAS dodont_simbus)
target_include_directories(dodont_simbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_simbus PUBLIC dodont::host dodont::envs)
dodont_target_options(dodont_simbus)

add_executable(dodont-simbus dodont_simbus.cc)
target_link_libraries(dodont-simbus PRIVATE dodont::simbus CLI11::CLI11)
dodont_target_options(dodont-simbus)
install(TARGETS dodont-simbus RUNTIME DESTINATION bin)
