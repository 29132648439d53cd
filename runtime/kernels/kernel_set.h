// The kernel sets: the scalar reference (the specification) and the optimised sets, chosen at run
// time on x86 (CPU features) and at build time on ARM. Every set produces the reference's bytes.
#pragma once

#include <cstdint>

#include "kernels/kernel_params.h"

namespace dodont {

struct KernelSet {
  const char* name;
  void (*fully_connected_16x8)(const FullyConnectedParams& p, const int16_t* in, int16_t* out);
  void (*fully_connected_16x8_blocked)(const FullyConnectedParams& p, const int16_t* in,
                                       int16_t* out);
  void (*fully_connected_16x16)(const FullyConnectedParams& p, const int16_t* in, int16_t* out);
  void (*fully_connected_8x8)(const FullyConnectedParams& p, const int8_t* in, int8_t* out);
  void (*conv2d_8x8)(const Conv2dParams& p, const int8_t* in, int8_t* out);
  // Activations through the file's tables (tanh, sigmoid, elu): s8 256 entries, s16 513 entries
  // with interpolation (kernels/reference/elementwise.h).
  void (*lookup_s8)(const int8_t* table, const int8_t* in, int8_t* out, uint64_t n);
  void (*lookup_s16)(const int16_t* table, const int16_t* in, int16_t* out, uint64_t n);
};

// Index 0 is always the reference. Sets the build lacks or the CPU cannot run are skipped. The
// list is made once, on first use (thread-safe), and never changes after that.
inline constexpr int kKernelSetReference = 0;
int kernel_set_count();
const KernelSet* kernel_set(int index);  // nullptr when out of range
int kernel_set_auto();                   // index of the fastest set this CPU runs
int kernel_set_find(const char* name);   // index of the set called `name`, -1 when absent

// The optimised sets, defined in kernels/<isa>/ (declared here so the dispatcher can list them).
// CMake defines DODONT_KERNELS_<ISA> when it compiles that folder for the target.
#if defined(DODONT_KERNELS_AVX2)
extern const KernelSet kKernelsAvx2;
#endif
#if defined(DODONT_KERNELS_AVX512VNNI)
extern const KernelSet kKernelsAvx512Vnni;
#endif
#if defined(DODONT_KERNELS_NEON)
extern const KernelSet kKernelsNeon;
#endif

}  // namespace dodont
