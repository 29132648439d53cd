# Benchmarks of the NN library (programs, not tests): built always so they cannot rot.
add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE dodont::nn)
dodont_target_options(nn_bench)
