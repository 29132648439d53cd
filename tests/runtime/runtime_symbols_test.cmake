# The built runtime library references no heap allocator, no libm and no exceptions, and its
# code contains no floating-point instructions (FORMAT.md §7: integer-only path).
execute_process(COMMAND ${NM} -u -C ${LIB} OUTPUT_VARIABLE undefined RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nm failed on ${LIB}")
endif()
foreach(sym malloc calloc realloc free "operator new" "operator delete" __cxa_throw
        __cxa_allocate_exception tanh tanhf exp expf expm1 log logf pow sqrt sqrtf frexp ldexp
        lround llround round roundf snprintf printf)
  string(REGEX MATCH "(^|\n)[ \tU]*${sym}(@[^\n]*)?(\n|$)" hit "${undefined}")
  if(hit)
    message(FATAL_ERROR "runtime library references '${sym}':\n${undefined}")
  endif()
endforeach()
execute_process(COMMAND ${OBJDUMP} -d --no-show-raw-insn ${LIB} OUTPUT_VARIABLE disasm RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "objdump failed on ${LIB}")
endif()
# scalar and packed float arithmetic and conversions (x86 mnemonics; ARM builds check nm only)
string(REGEX MATCH "[ \t]v?((add|sub|mul|div|sqrt|min|max|cvt[a-z0-9]*|fmadd[0-9a-z]*|comi|ucomi)(ss|sd|ps|pd)|cvtt?s[sd]2si)[ \t]" hit "${disasm}")
if(hit)
  message(FATAL_ERROR "runtime library contains a floating-point instruction: ${hit}")
endif()
message(STATUS "runtime library: no heap, no libm, no float instructions")
