# tests/integration/camera: V4l2Camera and FrameConverter on vivid, the kernel's virtual camera,
# inside the VM (../vm/README.md; prepare.sh loads vivid with one webcam input on /dev/video0).
# Sanitizer and fuzz builds instrument dodont::camera, which a static VM program cannot link.
if(DODONT_SANITIZE OR DODONT_FUZZ)
  return()
endif()
dodont_vm_executable(v4l2_capture_check v4l2_capture_check.cc LIBS dodont::camera)
target_include_directories(v4l2_capture_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
dodont_vm_test(NAME vm_v4l2_capture PAYLOAD camera_payload.sh BINARIES v4l2_capture_check
               TIMEOUT 120)

# dodont-run with the vivid camera against dodont-simbus: a synthetic policy and instruction CNN
# exported on the host at build time, frames allowed 300 ms (vm_pixel) or 30 ms (vm_pixel_fast,
# which a 25 fps camera cannot meet). The random network's scores are not a Do/Don't judgement;
# its threshold of 0.99 makes the monitor decide (trip) within the run, so that the replay has
# decisions to repeat.
if(NOT TARGET dodont-simbus)
  return()
endif()
set(vm_pixel ${CMAKE_CURRENT_BINARY_DIR}/vm_pixel.ddnt)
set(vm_pixel_fast ${CMAKE_CURRENT_BINARY_DIR}/vm_pixel_fast.ddnt)
add_custom_command(
  OUTPUT ${vm_pixel} ${vm_pixel_fast}
  COMMAND dodont-export synth --graph policy --arch mlp:14-64-64-6 --skill-dim 2 --seed 3
          -o vm_pixel_policy.ckpt --calib-out vm_pixel_policy.calib
  COMMAND dodont-export synth --graph instruction --arch cnn:64x64x6:16-32:32-1 --seed 5
          --calib-rows 400 -o vm_pixel_instruction.ckpt --calib-out vm_pixel_instruction.calib
  COMMAND dodont-export quantize vm_pixel_policy.ckpt vm_pixel_instruction.ckpt
          --calib vm_pixel_policy.calib --calib vm_pixel_instruction.calib --safety-threshold 0.99
          --frame-max-age-ms 300 -o ${vm_pixel}
  COMMAND dodont-export quantize vm_pixel_policy.ckpt vm_pixel_instruction.ckpt
          --calib vm_pixel_policy.calib --calib vm_pixel_instruction.calib --safety-threshold 0.99
          --frame-max-age-ms 30 -o ${vm_pixel_fast}
  DEPENDS dodont-export WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM
  COMMENT "exporting the VM camera test's synthetic policy and instruction network")
add_custom_target(vm_pixel_models ALL DEPENDS ${vm_pixel} ${vm_pixel_fast})
dodont_vm_test(NAME vm_run_v4l2_camera PAYLOAD run_payload.sh
               BINARIES dodont-simbus dodont-run
               FILES ${DODONT_VM_SCRIPTS}/payload_lib.sh
                     ${PROJECT_SOURCE_DIR}/models/profiles/cheetah.json
                     ${PROJECT_SOURCE_DIR}/models/mjcf/cheetah.xml ${vm_pixel} ${vm_pixel_fast}
               TIMEOUT 240)
