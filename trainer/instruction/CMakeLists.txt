# trainer/instruction/: DoDont's instruction network (training, checkpoint, per-transition pixel
# scorer), the distilled state scorer, and the dodont-render program.
# trainer/render and trainer/video land with this issue and are only used from here.
foreach(dep render video)
  if(NOT TARGET dodont_${dep})
    add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../${dep} ${CMAKE_CURRENT_BINARY_DIR}/../${dep})
  endif()
endforeach()
find_package(CLI11 REQUIRED)

find_package(nlohmann_json REQUIRED)

add_library(dodont_instruction STATIC
  calibration_pairs.cc
  camera_record.cc
  distill.cc
  instruction_net.cc
  instruction_train.cc
  metrics.cc
  pixel_scorer.cc
  trajectory_csv.cc
)
add_library(dodont::instruction ALIAS dodont_instruction)
target_include_directories(dodont_instruction PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_instruction PUBLIC dodont::nn dodont::render dodont::video
                                         PRIVATE dodont::file_io nlohmann_json::nlohmann_json)
dodont_target_options(dodont_instruction)

# The subcommands `instruction` and `distill` of dodont-train are built in trainer/apps
# (trainer/apps/instruction_command.cc).
add_executable(dodont-render ${PROJECT_SOURCE_DIR}/trainer/apps/render_main.cc)
target_link_libraries(dodont-render PRIVATE dodont::instruction CLI11::CLI11)
dodont_target_options(dodont-render)

# Training and scoring throughput at 1 and 2 threads (a benchmark program, not a test).
add_executable(dodont_instruction_bench bench/instruction_bench.cc)
target_link_libraries(dodont_instruction_bench PRIVATE dodont::instruction)
dodont_target_options(dodont_instruction_bench)
