# trainer/envs/: MuJoCo environments of the robots in models/mjcf/ (cheetah, quadruped, point mass).
include(GNUInstallDirs)

# Debian's MuJoCo 2.2.2 CMake package lists /usr/include/libqhull_r, which only libqhull-dev ships;
# without it CMake's generate step fails (docs/facts/mujoco-rendering.md §4).
if(NOT TARGET mujoco::mujoco)
  find_package(mujoco REQUIRED)
endif()
get_target_property(_dodont_mj_inc mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
if(_dodont_mj_inc)
  set(_dodont_mj_inc_kept "")
  foreach(dir IN LISTS _dodont_mj_inc)
    if(EXISTS "${dir}")
      list(APPEND _dodont_mj_inc_kept "${dir}")
    endif()
  endforeach()
  set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                        "${_dodont_mj_inc_kept}")
endif()

# The MJCF files: the source copy (build-tree programs) and the installed copy.
get_filename_component(DODONT_MJCF_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../models/mjcf
                       ABSOLUTE)
set(DODONT_MJCF_INSTALL_DIR ${CMAKE_INSTALL_FULL_DATADIR}/dodont/mjcf)

add_library(dodont_envs STATIC
  env.cc
  host_layout.cc
  joint_table.cc
  observation.cc
  reset_distribution.cc
  rewards.cc
  robot.cc
  robot_model.cc
)
add_library(dodont::envs ALIAS dodont_envs)
# Headers are included as "envs/env.h".
target_include_directories(dodont_envs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(dodont_envs PUBLIC cxx_std_20)
target_compile_definitions(dodont_envs PRIVATE
  DODONT_MJCF_SOURCE_DIR="${DODONT_MJCF_SOURCE_DIR}"
  DODONT_MJCF_INSTALL_DIR="${DODONT_MJCF_INSTALL_DIR}")
target_link_libraries(dodont_envs PUBLIC mujoco::mujoco)
dodont_target_options(dodont_envs)

install(DIRECTORY ${DODONT_MJCF_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dodont/mjcf
        FILES_MATCHING PATTERN "*.xml")

# Env steps/s against raw mj_step, per robot (a benchmark program, not a test).
add_executable(dodont_env_bench bench/env_bench.cc)
target_link_libraries(dodont_env_bench PRIVATE dodont::envs)
dodont_target_options(dodont_env_bench)
