# trainer/offline/: offline RL datasets: transitions recorded from an env without a task reward
# (dodont-train collect), in the model-file container (DESIGN.md).
add_library(dodont_offline STATIC dataset.cc)
add_library(dodont::offline ALIAS dodont_offline)
target_include_directories(dodont_offline PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_offline PUBLIC dodont::envs PRIVATE dodont::checkpoint dodont::metra)
dodont_target_options(dodont_offline)
