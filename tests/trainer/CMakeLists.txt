# Trainer tests (trainer/<dir> <-> tests/trainer/<dir>), each folder landing with its issue.
foreach(dir nn envs render video sac metra dodont instruction eval)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
