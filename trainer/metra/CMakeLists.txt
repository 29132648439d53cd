# trainer/metra/: METRA's phi, dual variable, reward and replay buffer on top of trainer/sac.
add_library(dodont_metra STATIC metra.cc replay_buffer.cc)
add_library(dodont::metra ALIAS dodont_metra)
target_include_directories(dodont_metra PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_metra PUBLIC dodont::sac)
dodont_target_options(dodont_metra)

# SAC + METRA gradient steps/s (a benchmark program, not a test).
add_executable(dodont_metra_bench bench/metra_bench.cc)
target_link_libraries(dodont_metra_bench PRIVATE dodont::metra)
dodont_target_options(dodont_metra_bench)
