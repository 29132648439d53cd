# trainer/: float32 training (NN library, environments, SAC, METRA, DoDont, instruction network).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Eigen's kernels gain 2-4x from AVX2/AVX-512 over the baseline SSE2. Trainer binaries run on the
# machine that builds them; turn this off to build trainer binaries for another CPU.
option(DODONT_TRAINER_NATIVE "Compile the trainer for the build machine's CPU (-march=native)" ON)

# The trainer's parts, in dependency order, then apps/ (the dodont-train binary); render/ and
# video/ come in through instruction/. Every part is required: a missing one stops the configure.
foreach(dir nn envs sac metra hilp checkpoint offline evaluation tasks dodont instruction apps)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    message(FATAL_ERROR "trainer/${dir}/CMakeLists.txt is missing: trainer/${dir} is a required "
                        "part of the trainer (configure with -DDODONT_BUILD_TRAINER=OFF to build "
                        "without the trainer)")
  endif()
  add_subdirectory(${dir})
endforeach()
