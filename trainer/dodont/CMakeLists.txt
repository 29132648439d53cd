# trainer/dodont/: DoDont reward shaping and scorer, the skills training job, evaluation.
find_package(ZLIB REQUIRED)
add_library(dodont_dodont STATIC checkpoint_io.cc dodont.cc evaluate.cc skill_trainer.cc)
add_library(dodont::dodont ALIAS dodont_dodont)
target_include_directories(dodont_dodont PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_dodont PUBLIC dodont::metra dodont::envs PRIVATE ZLIB::ZLIB)
dodont_target_options(dodont_dodont)
