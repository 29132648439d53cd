// dodont-kernel-equivalence-check: every optimised kernel set of this build against the scalar
// reference, byte for byte, on every case of the kernel-equivalence harness
// (kernel_equivalence.h), without gtest, so tests/golden/bitexact.sh can run it on the ARM cross
// builds under qemu-user. Exit status: 0 when every set equals the reference, 1 naming the first
// differing case (or the case that faulted), 2 on bad arguments or a missing --require'd set.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "kernel_equivalence.h"

namespace {

int usage() {
  std::fprintf(stderr, "usage: dodont-kernel-equivalence-check [--require SET]... [--seed N]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dodont;
  std::vector<const char*> required;
  uint64_t seed = 0;  // added to every group's own seed
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--require") == 0 && a + 1 < argc) {
      required.push_back(argv[++a]);
    } else if (std::strcmp(argv[a], "--seed") == 0 && a + 1 < argc) {
      char* end = nullptr;
      seed = std::strtoull(argv[++a], &end, 10);
      if (*end != '\0') return usage();
    } else {
      return usage();
    }
  }
  const std::vector<const KernelSet*> sets = equivalence::optimised_sets();
  for (const char* name : required) {
    const bool found = std::any_of(sets.begin(), sets.end(), [name](const KernelSet* s) {
      return std::strcmp(s->name, name) == 0;
    });
    if (!found) {
      std::fprintf(stderr, "kernel-equivalence: kernel set '%s' is not in this build\n", name);
      return 2;
    }
  }
  if (sets.empty()) {
    std::printf("kernel-equivalence: no optimised kernel sets in this build, nothing to compare\n");
    return 0;
  }
  equivalence::report_faults();
  const std::clock_t start = std::clock();
  long cases = 0;
  for (int g = 0; g < equivalence::group_count(); ++g) {
    std::string failure;
    if (!equivalence::run_group(g, sets, seed, &cases, &failure)) {
      std::printf("kernel-equivalence: FAILED: %s\n", failure.c_str());
      return 1;
    }
  }
  std::printf("kernel-equivalence: %ld cases in %d groups, every set equal to the reference:",
              cases, equivalence::group_count());
  for (const KernelSet* s : sets) std::printf(" %s", s->name);
  std::printf(" (seed %llu, %.1f s CPU)\n", static_cast<unsigned long long>(seed),
              static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC);
  return 0;
}
