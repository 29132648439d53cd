# tools/bench/: dodont-bench-runtime, our runtime against Eigen fp32 and XNNPACK (a program, not a test).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_path(XNNPACK_INCLUDE_DIR xnnpack.h REQUIRED)
find_library(XNNPACK_LIBRARY XNNPACK REQUIRED)
find_library(PTHREADPOOL_LIBRARY pthreadpool REQUIRED)

# The Eigen peer is built the way an Eigen user would build it for this machine.
add_library(dodont_bench_eigen STATIC eigen_peer.cc)
target_link_libraries(dodont_bench_eigen PRIVATE Eigen3::Eigen)
target_compile_options(dodont_bench_eigen PRIVATE -O3 -march=native)
dodont_target_options(dodont_bench_eigen)
# gcc 12 flags its own AVX-512 intrinsic headers once Eigen's packets inline (GCC PR 105593)
target_compile_options(dodont_bench_eigen PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)

add_executable(dodont-bench-runtime runtime_bench.cc bench_models.cc xnnpack_peer.cc)
target_include_directories(dodont-bench-runtime PRIVATE ${XNNPACK_INCLUDE_DIR}
                                                        ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(dodont-bench-runtime PRIVATE dodont::model_writer dodont::file_io dodont_export dodont_bench_eigen
                      ${XNNPACK_LIBRARY} ${PTHREADPOOL_LIBRARY})
dodont_target_options(dodont-bench-runtime)
