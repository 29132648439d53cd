// The kernel-equivalence harness: every case that compares the optimised kernel sets of a build
// with the scalar reference, byte for byte, in one place, so the two programs that run it cannot
// drift apart: dodont-kernel-equivalence-check (no gtest, so tests/golden/bitexact.sh runs it on
// the ARM cross builds under qemu-user) and tests/runtime/kernel_equivalence_test (gtest, also
// under ASan and UBSan). It needs the runtime alone (DODONT_RUNTIME_ONLY builds it).
//
// The cases come in groups, each seeded on its own so that a group's cases do not depend on which
// groups ran before it (a gtest filter runs one). Every case puts its inputs, weights and tables
// at the end of a mapping whose next page is inaccessible, so a kernel reading past a ragged tail
// faults, and leaves canary elements after the outputs, so one writing past them differs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/kernel_set.h"

namespace dodont::equivalence {

// The groups, in the order dodont-kernel-equivalence-check runs them.
int group_count();
const char* group_name(int group);  // a gtest-friendly name, e.g. "FullyConnected16x8"

// This build's kernel sets other than the reference (index 0).
std::vector<const KernelSet*> optimised_sets();

// Generates the cases of `group` from its own seed plus seed_offset (0: the cases both programs
// run by default) and compares every set in `sets` with the reference on each, stopping at the
// first difference. Adds the cases run to *cases; false with *failure set to one line naming the
// set, the case and the first differing element.
bool run_group(int group, const std::vector<const KernelSet*>& sets, uint64_t seed_offset,
               long* cases, std::string* failure);

// From now on a fault (a read or write outside a case's buffers, caught by a guard page) prints
// the case being run and exits with status 1.
void report_faults();

}  // namespace dodont::equivalence
