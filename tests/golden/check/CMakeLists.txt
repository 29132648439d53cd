# dodont-golden-check: the runtime-only program the bit-exact checks build for every target.
add_executable(dodont-golden-check golden_check.cc)
target_link_libraries(dodont-golden-check PRIVATE dodont::runtime)
target_include_directories(dodont-golden-check PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
dodont_target_options(dodont-golden-check)
