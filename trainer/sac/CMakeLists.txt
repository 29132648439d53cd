# trainer/sac/: soft actor-critic (METRA's variant) on the NN library.
add_library(dodont_sac STATIC sac.cc)
add_library(dodont::sac ALIAS dodont_sac)
target_include_directories(dodont_sac PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_sac PUBLIC dodont::nn)
dodont_target_options(dodont_sac)
