// Kernel-set dispatch: the reference always, then what the build has and the CPU supports.
#include "kernels/kernel_set.h"

#include "kernels/reference/conv2d_8x8.h"
#include "kernels/reference/elementwise.h"
#include "kernels/reference/fully_connected.h"

namespace dodont {
namespace {

constexpr KernelSet kKernelsReference = {
    "reference",
    ref::fully_connected_16x8,
    ref::fully_connected_16x8_blocked,
    ref::fully_connected_16x16,
    ref::fully_connected_8x8,
    ref::conv2d_8x8,
    ref::lookup_s8,
    ref::lookup_s16,
};

#if defined(DODONT_KERNELS_AVX2)
bool cpu_has_avx2() {
  return __builtin_cpu_supports("avx2");
}
#endif
#if defined(DODONT_KERNELS_AVX512VNNI)
bool cpu_has_avx512vnni() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
}
#endif

// Sets this machine can run, slowest first.
struct Available {
  const KernelSet* sets[4];
  int count;
};

Available detect_sets() {
  Available a{{&kKernelsReference, nullptr, nullptr, nullptr}, 1};
#if defined(DODONT_KERNELS_AVX2) || defined(DODONT_KERNELS_AVX512VNNI)
  __builtin_cpu_init();
#endif
#if defined(DODONT_KERNELS_AVX2)
  if (cpu_has_avx2()) a.sets[a.count++] = &kKernelsAvx2;
#endif
#if defined(DODONT_KERNELS_AVX512VNNI)
  if (cpu_has_avx512vnni()) a.sets[a.count++] = &kKernelsAvx512Vnni;
#endif
#if defined(DODONT_KERNELS_NEON)
  a.sets[a.count++] = &kKernelsNeon;
#endif
  return a;
}

// Detected once; the C++ static initialisation is thread-safe and the list is const afterwards
// (graph_run looks a set up on every call).
const Available& available_sets() {
  static const Available a = detect_sets();
  return a;
}

bool same_name(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

}  // namespace

int kernel_set_count() {
  return available_sets().count;
}

const KernelSet* kernel_set(int index) {
  const Available& a = available_sets();
  return index >= 0 && index < a.count ? a.sets[index] : nullptr;
}

int kernel_set_auto() {
  return available_sets().count - 1;
}

int kernel_set_find(const char* name) {
  const Available& a = available_sets();
  for (int i = 0; name && i < a.count; ++i) {
    if (same_name(a.sets[i]->name, name)) return i;
  }
  return -1;
}

}  // namespace dodont
