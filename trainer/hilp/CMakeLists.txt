# trainer/hilp/: HILP (Park et al., ICML 2024), offline skills from datasets of trainer/offline:
# the Hilbert representation objective so far.
add_library(dodont_hilp STATIC hilbert_value.cc)
add_library(dodont::hilp ALIAS dodont_hilp)
target_include_directories(dodont_hilp PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_hilp PUBLIC dodont::nn)
dodont_target_options(dodont_hilp)
