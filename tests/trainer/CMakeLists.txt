# Trainer tests (trainer/<dir> <-> tests/trainer/<dir>). Every folder listed is required: a missing
# one stops the configure instead of dropping its tests without a word.
foreach(dir nn envs render video sac metra hilp tasks offline dodont instruction)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    message(FATAL_ERROR "tests/trainer/${dir}/CMakeLists.txt is missing: its tests would silently "
                        "not run")
  endif()
  add_subdirectory(${dir})
endforeach()
