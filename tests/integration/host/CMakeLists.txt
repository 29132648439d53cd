# tests/integration/host: the robot host's binaries on real SocketCAN in the VM (../vm/README.md):
# the MIT codec against can-utils, dodont-bridge against dodont-simbus over vcan (e-stop, ENOBUFS,
# bus-off), all in one boot; and the loop benchmark (vm_loop_bench, figures only).
# Sanitizer and fuzz builds instrument dodont::host but build this folder without instrumentation
# (../CMakeLists.txt), and do not run VM tests: nothing to build here then.
if(DODONT_SANITIZE OR DODONT_FUZZ)
  return()
endif()
dodont_vm_executable(codec_vm_check codec_vm_check.cc LIBS dodont::host)
target_include_directories(codec_vm_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# The loop benchmark on vcan and in-process inside the VM: prints figures, checks only that it ran.
dodont_vm_test(NAME vm_loop_bench PAYLOAD bench_payload.sh BINARIES dodont-bench-loop
               FILES ${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json
                     ${PROJECT_SOURCE_DIR}/tests/firmware_host/testdata/runner_golden.ddnt
               TIMEOUT 150)

# dodont-simbus is dynamic (MuJoCo): run.sh copies its ldd libraries into the guest.
if(NOT TARGET dodont-simbus)
  return()  # tools off (DODONT_BUILD_TOOLS): nothing to run the bridge against
endif()
# dodont-run's model: a random policy (12-D cheetah q, qd + 2-D skill -> 6 joint targets), exported
# on the host at build time.
set(vm_policy ${CMAKE_CURRENT_BINARY_DIR}/vm_policy.ddnt)
add_custom_command(
  OUTPUT ${vm_policy}
  COMMAND dodont-export synth --graph policy --arch mlp:14-64-64-6 --skill-dim 2 --seed 3
          -o vm_policy.ckpt --calib-out vm_policy.calib
  COMMAND dodont-export quantize vm_policy.ckpt --calib vm_policy.calib -o ${vm_policy}
  DEPENDS dodont-export WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM
  COMMENT "exporting the VM test's synthetic policy")
add_custom_target(vm_host_policy ALL DEPENDS ${vm_policy})

dodont_vm_test(NAME vm_host_bridge_simbus PAYLOAD host_payload.sh
               BINARIES codec_vm_check dodont-bridge dodont-simbus dodont-run
               HOST_PROGRAMS cansend candump
               FILES ${DODONT_VM_SCRIPTS}/payload_lib.sh
                     ${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json
                     ${PROJECT_SOURCE_DIR}/models/mjcf/cheetah.xml ${vm_policy}
               TIMEOUT 240)

# A trained cheetah skill for the same comparison: the short-trained checkpoint of
# tests/simbus/testdata exported with its named skills (3 % action budget: it misses the default
# 2 %, see tests/simbus/trained_gap_test.cc), at build time.
set(simbus_testdata ${PROJECT_SOURCE_DIR}/tests/simbus/testdata)
set(vm_trained ${CMAKE_CURRENT_BINARY_DIR}/vm_trained.ddnt)
add_custom_command(
  OUTPUT ${vm_trained}
  COMMAND dodont-export quantize ${simbus_testdata}/cheetah_metra_w64.dodont
          --calib ${simbus_testdata}/cheetah_metra_w64.calib.dodont
          --skills ${simbus_testdata}/skills.json --max-action-error 0.03 -o ${vm_trained}
  DEPENDS dodont-export ${simbus_testdata}/cheetah_metra_w64.dodont
          ${simbus_testdata}/cheetah_metra_w64.calib.dodont ${simbus_testdata}/skills.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM
  COMMENT "exporting the VM test's trained cheetah skills")
add_custom_target(vm_trained_policy ALL DEPENDS ${vm_trained})
# The trained quadruped (16 hinge motors, servo actions) for the same payload, at the 1 % budget.
set(vm_quadruped ${CMAKE_CURRENT_BINARY_DIR}/vm_quadruped.ddnt)
add_custom_command(
  OUTPUT ${vm_quadruped}
  COMMAND dodont-export quantize ${simbus_testdata}/quadruped_metra_w64.dodont
          --calib ${simbus_testdata}/quadruped_metra_w64.calib.dodont
          --skills ${simbus_testdata}/quadruped_metra_w64.skills.json --max-action-error 0.01
          -o ${vm_quadruped}
  DEPENDS dodont-export ${simbus_testdata}/quadruped_metra_w64.dodont
          ${simbus_testdata}/quadruped_metra_w64.calib.dodont
          ${simbus_testdata}/quadruped_metra_w64.skills.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM
  COMMENT "exporting the VM test's trained quadruped skills")
add_custom_target(vm_quadruped_policy ALL DEPENDS ${vm_quadruped})

# The bus-vs-trainer return gap over vcan (dodont-simbus-compare --can), position and torque mode
# with the tolerance of simbus_return_gap_test, and a trained skill through the body-state node.
# Lockstep on the episode's clock: cheetah.json as is.
dodont_vm_test(NAME vm_simbus_return_gap PAYLOAD return_gap_payload.sh
               BINARIES dodont-simbus-compare
               FILES ${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json
                     ${PROJECT_SOURCE_DIR}/models/mjcf/cheetah.xml
                     ${simbus_testdata}/cheetah_metra_w64.dodont ${vm_trained}
                     ${PROJECT_SOURCE_DIR}/models/profiles/quadruped.json
                     ${PROJECT_SOURCE_DIR}/models/mjcf/quadruped.xml
                     ${simbus_testdata}/quadruped_metra_w64.dodont ${vm_quadruped}
               TIMEOUT 600)
