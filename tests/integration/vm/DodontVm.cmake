# dodont_vm_test(): a ctest test that boots the SocketCAN VM once and runs a payload in it (README.md).
include_guard(GLOBAL)

# The prepared kernel and initramfs are cached here; the fixture test dodont_vm_prepare fills it.
set(DODONT_VM_DIR ${PROJECT_BINARY_DIR}/vm CACHE PATH "Cache of the SocketCAN test VM (kernel, initramfs)")
set(DODONT_VM_SCRIPTS ${CMAKE_CURRENT_LIST_DIR} CACHE INTERNAL "tests/integration/vm")

# dodont_vm_test(NAME name PAYLOAD script [BINARIES target_or_path...] [HOST_PROGRAMS name...]
#                [FILES path...] [TIMEOUT seconds] [LABELS label...])
# PAYLOAD runs as /payload/run.sh under busybox sh, as root, cwd /payload. BINARIES (CMake targets or
# paths) and HOST_PROGRAMS (looked up on the host's PATH, e.g. cansend) land in /payload/bin, on PATH;
# dynamic ones bring their shared libraries. FILES land in /payload. Files the payload writes to
# $VM_OUT come back to <build>/<dir>/<name>.vm/artifacts/. The test passes only when the VM booted,
# the payload exited 0 and the VM reported it; the label is always `integration`.
function(dodont_vm_test)
  cmake_parse_arguments(V "" "NAME;PAYLOAD;TIMEOUT" "BINARIES;HOST_PROGRAMS;FILES;LABELS" ${ARGN})
  if(NOT V_NAME OR NOT V_PAYLOAD)
    message(FATAL_ERROR "dodont_vm_test: NAME and PAYLOAD are required")
  endif()
  if(NOT V_TIMEOUT)
    set(V_TIMEOUT 120)
  endif()
  cmake_path(ABSOLUTE_PATH V_PAYLOAD BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set(args --vm-dir ${DODONT_VM_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/${V_NAME}.vm
           --payload ${V_PAYLOAD} --timeout ${V_TIMEOUT})
  foreach(b IN LISTS V_BINARIES)
    if(TARGET ${b})
      list(APPEND args --bin $<TARGET_FILE:${b}>)
    else()
      list(APPEND args --bin ${b})
    endif()
  endforeach()
  foreach(h IN LISTS V_HOST_PROGRAMS)
    list(APPEND args --host-bin ${h})
  endforeach()
  foreach(f IN LISTS V_FILES)
    cmake_path(ABSOLUTE_PATH f BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    list(APPEND args --file ${f})
  endforeach()
  add_test(NAME ${V_NAME} COMMAND ${DODONT_VM_SCRIPTS}/run.sh ${args})
  # The guest's own timeout fires first; the margin covers the boot and the host-side kill.
  math(EXPR ctest_timeout "${V_TIMEOUT} + 150")
  set_tests_properties(${V_NAME} PROPERTIES LABELS "integration;${V_LABELS}" TIMEOUT ${ctest_timeout}
                       FIXTURES_REQUIRED dodont_vm PROCESSORS 2)
endfunction()

# A program that runs inside the VM: linked statically, so the guest needs no libraries. Where the
# directory carries sanitizer or fuzzer link flags (which cannot link statically) it stays dynamic,
# and run.sh copies its libraries into the guest instead.
# dodont_vm_executable(target sources... [LIBS libs...])
function(dodont_vm_executable target)
  cmake_parse_arguments(E "" "" "LIBS" ${ARGN})
  add_executable(${target} ${E_UNPARSED_ARGUMENTS})
  target_link_libraries(${target} PRIVATE ${E_LIBS})
  get_property(dir_link_options DIRECTORY PROPERTY LINK_OPTIONS)
  if(NOT dir_link_options MATCHES "-fsanitize")
    target_link_options(${target} PRIVATE -static)
  endif()
  dodont_target_options(${target})
endfunction()
