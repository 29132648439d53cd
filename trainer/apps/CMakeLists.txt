# trainer/apps/: the dodont-train binary; each subcommand registers itself from its own file.
find_package(CLI11 CONFIG QUIET)
add_executable(dodont_train dodont_train.cc controller_command.cc eval_command.cc expert_command.cc
                            skills_command.cc calibrate_command.cc layout_command.cc)
set_target_properties(dodont_train PROPERTIES OUTPUT_NAME dodont-train)
target_include_directories(dodont_train PRIVATE ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_train PRIVATE dodont::dodont dodont::tasks dodont::evaluation)
if(TARGET CLI11::CLI11)
  target_link_libraries(dodont_train PRIVATE CLI11::CLI11)
endif()
# `instruction` and `distill` (trainer/instruction).
target_sources(dodont_train PRIVATE instruction_command.cc)
target_link_libraries(dodont_train PRIVATE dodont::instruction)
# `collect` (trainer/offline).
target_sources(dodont_train PRIVATE collect_command.cc)
target_link_libraries(dodont_train PRIVATE dodont::offline)
dodont_target_options(dodont_train)
