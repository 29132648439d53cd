# tools/: one main() per binary over the shared libraries.
find_package(CLI11 REQUIRED)

add_executable(dodont-inspect inspect/dodont_inspect.cc)
target_link_libraries(dodont-inspect PRIVATE dodont::model_writer CLI11::CLI11)
dodont_target_options(dodont-inspect)
install(TARGETS dodont-inspect RUNTIME DESTINATION bin)

if(DODONT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
