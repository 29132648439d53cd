# trainer/nn/: the small float32 NN library on Eigen (layers, losses, Adam, init, checkpoints).
find_package(Threads REQUIRED)

add_library(dodont_nn STATIC
  activations.cc
  adam.cc
  checkpoint.cc
  conv2d.cc
  init.cc
  linear.cc
  losses.cc
  matmul.cc
  sequential.cc
)
add_library(dodont::nn ALIAS dodont_nn)
# Headers are included as "nn/linear.h".
target_include_directories(dodont_nn PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_nn PUBLIC Eigen3::Eigen dodont::model_writer Threads::Threads)
# Every translation unit that sees Eigen through this library must agree on these (ODR):
# - GEMM packing blocks up to 4 MiB each live on the stack, so products never call malloc
#   (matmul.h). Eigen's packed lhs block is kc x mc floats; for width 1024 and batch 256 it is
#   520 x 1024 x 4 B = 2.1 MB here, so 4 MiB covers widths up to ~1500; wider layers still work but
#   their products allocate.
# - Eigen never starts OpenMP threads of its own (matmul.h splits large products itself).
target_compile_definitions(dodont_nn PUBLIC EIGEN_STACK_ALLOCATION_LIMIT=4194304
                                            EIGEN_DONT_PARALLELIZE)
if(DODONT_TRAINER_NATIVE)
  target_compile_options(dodont_nn PUBLIC -march=native)
endif()
# GCC 12 reports "'__Y' may be used uninitialized" inside its own avx512fintrin.h wherever Eigen's
# AVX-512 packet code is inlined (a false positive in the compiler's header, not in our code).
target_compile_options(dodont_nn PUBLIC $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
dodont_target_options(dodont_nn)

add_subdirectory(bench)
