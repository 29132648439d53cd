# trainer/dodont/: DoDont reward shaping and scorer, the skills training job, evaluation, goal
# reaching and the goal controller, the task expert, plots.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(dodont_dodont STATIC
  checkpoint_io.cc
  config_values.cc
  calibration_rollouts.cc
  dodont.cc
  evaluate.cc
  expert.cc
  goals.cc
  obs_normalizer.cc
  plots.cc
  sac_task.cc
  skill_trainer.cc
)
add_library(dodont::dodont ALIAS dodont_dodont)
target_include_directories(dodont_dodont PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_dodont PUBLIC dodont::metra dodont::envs
                      PRIVATE dodont::metadata opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(dodont_dodont SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
dodont_target_options(dodont_dodont)
