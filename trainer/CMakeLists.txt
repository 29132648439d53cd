# trainer/: float32 training (NN library, environments, SAC, METRA, DoDont, instruction network).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Eigen's kernels gain 2-4x from AVX2/AVX-512 over the baseline SSE2. Trainer binaries run on the
# machine that builds them; turn this off to build trainer binaries for another CPU.
option(DODONT_TRAINER_NATIVE "Compile the trainer for the build machine's CPU (-march=native)" ON)

# Folders that land with their issues.
foreach(dir nn envs sac metra dodont instruction eval)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/apps/CMakeLists.txt)  # the dodont-train binary
  add_subdirectory(apps)
endif()
