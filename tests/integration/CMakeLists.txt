# tests/integration: real SocketCAN in a QEMU VM (vm/README.md): the harness and its first tests.
include(${CMAKE_CURRENT_SOURCE_DIR}/vm/DodontVm.cmake)

# These programs run in the VM as static binaries; sanitizer and fuzzer instrumentation (added
# globally in sanitizer builds) cannot be linked statically, so this folder builds without it.
set_property(DIRECTORY PROPERTY COMPILE_OPTIONS "")
set_property(DIRECTORY PROPERTY LINK_OPTIONS "")

add_library(dodont_vm_netlink STATIC vm/can_netlink.cc)
target_include_directories(dodont_vm_netlink PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
dodont_target_options(dodont_vm_netlink)

# The VM's link tool, baked into the initramfs by prepare.sh.
dodont_vm_executable(dodont_vm_canlink vm/canlink.cc LIBS dodont_vm_netlink)

# Downloads (first time) and builds the VM into DODONT_VM_DIR; cached afterwards (about 1 s).
add_test(NAME dodont_vm_prepare
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm/prepare.sh ${DODONT_VM_DIR} $<TARGET_FILE:dodont_vm_canlink>)
set_tests_properties(dodont_vm_prepare PROPERTIES FIXTURES_SETUP dodont_vm LABELS integration TIMEOUT 600)

# The harness must turn a failing payload into a failing test (exit 1 with the guest's status).
add_test(NAME vm_harness_reports_failure
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm/expect_failure.sh ${CMAKE_CURRENT_SOURCE_DIR}/vm/run.sh
                 --vm-dir ${DODONT_VM_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/vm_harness_reports_failure.vm
                 --payload ${CMAKE_CURRENT_SOURCE_DIR}/failing_payload.sh --timeout 60)
set_tests_properties(vm_harness_reports_failure PROPERTIES LABELS integration TIMEOUT 200
                     FIXTURES_REQUIRED dodont_vm PROCESSORS 2)

dodont_vm_executable(socketcan_smoke socketcan_smoke.cc)
dodont_vm_test(NAME vm_socketcan_smoke PAYLOAD smoke_payload.sh BINARIES socketcan_smoke
               HOST_PROGRAMS cansend candump)

dodont_vm_executable(socketcan_backpressure socketcan_backpressure.cc LIBS dodont_vm_netlink)
dodont_vm_test(NAME vm_socketcan_backpressure PAYLOAD backpressure_payload.sh
               BINARIES socketcan_backpressure)
add_subdirectory(host)
add_subdirectory(camera)
add_subdirectory(sweep)
