// Every optimised kernel set against the scalar reference, byte for byte: the case groups of the
// kernel-equivalence harness (tests/golden/check/kernel_equivalence.h, the same cases
// dodont-kernel-equivalence-check runs on the ARM builds), one test each; then the kernel-set list.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "kernel_equivalence.h"
#include "kernels/kernel_set.h"

namespace dodont {
namespace {

class KernelEquivalence : public ::testing::TestWithParam<int> {};

TEST_P(KernelEquivalence, EverySetEqualsTheReference) {
  const std::vector<const KernelSet*> sets = equivalence::optimised_sets();
  if (sets.empty()) GTEST_SKIP() << "no optimised kernel sets in this build, nothing to compare";
  equivalence::report_faults();
  long cases = 0;
  std::string failure;
  EXPECT_TRUE(equivalence::run_group(GetParam(), sets, 0, &cases, &failure)) << failure;
  EXPECT_GT(cases, 0);
}

std::string group_name(const ::testing::TestParamInfo<int>& info) {
  return equivalence::group_name(info.param);
}

INSTANTIATE_TEST_SUITE_P(Groups, KernelEquivalence, ::testing::Range(0, equivalence::group_count()),
                         group_name);

TEST(KernelSets, ReferenceIsAlwaysFirstAndAutoIsTheLast) {
  ASSERT_GE(kernel_set_count(), 1);
  EXPECT_STREQ(kernel_set(kKernelSetReference)->name, "reference");
  EXPECT_EQ(kernel_set_auto(), kernel_set_count() - 1);
  EXPECT_EQ(kernel_set(kernel_set_count()), nullptr);
  EXPECT_EQ(kernel_set(-1), nullptr);
  // listed once: the same pointers on every call, and every set found by its name
  for (int i = 0; i < kernel_set_count(); ++i) {
    EXPECT_EQ(kernel_set(i), kernel_set(i));
    EXPECT_EQ(kernel_set_find(kernel_set(i)->name), i);
  }
  EXPECT_EQ(kernel_set_find("avx9000"), -1);
  EXPECT_EQ(kernel_set_find(nullptr), -1);
  // the public listing and selection by name
  ASSERT_EQ(kernels_count(), kernel_set_count());
  EXPECT_STREQ(kernels_name(kernels_count() - 1), kernels_auto_name());
  EXPECT_EQ(kernels_name(kernels_count()), nullptr);
  State s{};
  Error err;
  for (int i = kernels_count() - 1; i >= 0; --i) {
    ASSERT_EQ(state_use_kernels(s, kernels_name(i), &err), Status::kOk) << err.message;
    EXPECT_EQ(s.kernels, i);
  }
  EXPECT_EQ(state_use_kernels(s, "avx9000", &err), Status::kNotFound);
  EXPECT_NE(std::strstr(err.message, "avx9000"), nullptr) << err.message;
  EXPECT_EQ(s.kernels, 0) << "a failed selection must leave the state as it was";
#if defined(__x86_64__)
  if (__builtin_cpu_supports("avx2")) {
    EXPECT_GE(kernel_set_count(), 2) << "this CPU has AVX2 but no AVX2 kernel set was built";
  }
#endif
}

}  // namespace
}  // namespace dodont
