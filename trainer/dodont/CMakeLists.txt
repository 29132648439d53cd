# trainer/dodont/: DoDont itself: the instruction-weighted reward on METRA, the skills training job
# (with its observation normaliser and calibration rollouts).
add_library(dodont_dodont STATIC
  calibration_rollouts.cc
  dodont.cc
  obs_normalizer.cc
  skill_trainer.cc
)
add_library(dodont::dodont ALIAS dodont_dodont)
target_include_directories(dodont_dodont PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_dodont PUBLIC dodont::metra dodont::envs dodont::checkpoint
                      dodont::evaluation PRIVATE dodont::metadata)
dodont_target_options(dodont_dodont)
