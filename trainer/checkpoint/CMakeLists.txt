# trainer/checkpoint/: a training run's files: trainer state (networks, Adam moments, SAC state,
# the replay buffer) <-> model-file tensors, the runner.* keys a checkpoint carries, and the
# parsing of `key = value` settings the jobs share.
add_library(dodont_checkpoint STATIC checkpoint_io.cc config_values.cc)
add_library(dodont::checkpoint ALIAS dodont_checkpoint)
target_include_directories(dodont_checkpoint PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_checkpoint PUBLIC dodont::metra dodont::envs dodont::model_writer dodont::file_io
                      PRIVATE dodont::metadata)
dodont_target_options(dodont_checkpoint)
