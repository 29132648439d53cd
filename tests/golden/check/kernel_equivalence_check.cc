// dodont-kernel-equivalence-check: every optimised kernel set of this build against the scalar
// reference, byte for byte, without gtest, so tests/golden/bitexact.sh can run it on the ARM
// cross builds under qemu-user. Covers random and ragged shapes, K from 1 to 8199 (every int32
// widening boundary of the 16x8 kernels), the value extremes the loader allows (weights +-127,
// 16x16 weights +-32767, inputs at the dtype limits), accumulators at the edge of their domain
// (2^47 for 16x8, 2^31 for 8x8) and biases that cancel huge partial sums so a lane overflow shows
// in the output. Inputs and weights end at an inaccessible page, so a kernel reading past a ragged
// tail faults (reported). Exit status: 0 when every set equals the reference, 1 naming the first
// differing case, 2 on bad arguments or a missing --require'd set.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include "kernels/kernel_set.h"
#include "kernels/reference/conv2d_8x8.h"
#include "kernels/reference/elementwise.h"
#include "kernels/reference/fully_connected.h"

namespace {

using namespace dodont;

constexpr int64_t kBound16x8 = int64_t{1} << 47;  // |bias| + 32768 sum|w| < 2^47 (FORMAT.md §7)
constexpr int64_t kBound8x8 = int64_t{1} << 31;   // |bias| + 128 sum|w| < 2^31

// splitmix64
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  int64_t uniform(int64_t lo, int64_t hi) {  // in [lo, hi]
    return lo + static_cast<int64_t>(next() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool chance(int percent) { return uniform(0, 99) < percent; }

 private:
  uint64_t state_;
};

// The case being run, printed if a kernel faults.
char g_case[256] = "setup";

void on_fault(int) {
  const char head[] = "kernel-equivalence: FAILED: fault (read or write outside a buffer) in ";
  [[maybe_unused]] ssize_t r = write(2, head, sizeof head - 1);
  r = write(2, g_case, std::strlen(g_case));
  r = write(2, "\n", 1);
  _exit(1);
}

// n elements that end where an inaccessible page begins.
template <typename T>
class Guarded {
 public:
  explicit Guarded(size_t n) : n_(n) {
    const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
    bytes_ = (n * sizeof(T) + page - 1) / page * page + page;
    void* base = mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (base == MAP_FAILED) {
      std::fprintf(stderr, "kernel-equivalence: cannot map %zu bytes\n", bytes_);
      std::exit(2);
    }
    base_ = static_cast<unsigned char*>(base);
    mprotect(base_ + bytes_ - page, page, PROT_NONE);
    data_ = reinterpret_cast<T*>(base_ + bytes_ - page - n * sizeof(T));
  }
  ~Guarded() { munmap(base_, bytes_); }
  Guarded(const Guarded&) = delete;
  Guarded& operator=(const Guarded&) = delete;
  T* data() { return data_; }
  T& operator[](size_t i) { return data_[i]; }
  size_t size() const { return n_; }

 private:
  size_t n_, bytes_;
  unsigned char* base_;
  T* data_;
};

// Value patterns: 0 random; 1 every product at +max (w -127, x min); 2 every product at -max
// (w +127, x min); 3 random signs at the extremes; 4 alternating signs, products all +max.
constexpr int kPatterns = 5;

int8_t pattern_weight(Rng& rng, int pattern, size_t i) {
  switch (pattern) {
    case 1:
      return -127;
    case 2:
      return 127;
    case 3:
      return rng.chance(50) ? int8_t{127} : int8_t{-127};
    case 4:
      return i % 2 ? int8_t{127} : int8_t{-127};
    default:
      return static_cast<int8_t>(rng.uniform(-127, 127));
  }
}

// The 16x16 weights follow the same patterns at +-32767 (a vpmaddwd pair then reaches 2^31 - 2^16).
int16_t pattern_weight16(Rng& rng, int pattern, size_t i) {
  switch (pattern) {
    case 1:
      return -32767;
    case 2:
      return 32767;
    case 3:
      return rng.chance(50) ? int16_t{32767} : int16_t{-32767};
    case 4:
      return i % 2 ? int16_t{32767} : int16_t{-32767};
    default:
      return static_cast<int16_t>(rng.uniform(-32767, 32767));
  }
}

template <typename T>
T pattern_input(Rng& rng, int pattern, size_t i) {
  const int64_t lo = sizeof(T) == 2 ? -32768 : -128, hi = sizeof(T) == 2 ? 32767 : 127;
  switch (pattern) {
    case 1:
    case 2:
      return static_cast<T>(lo);
    case 3:
      return static_cast<T>(rng.chance(50) ? lo : hi);
    case 4:
      return static_cast<T>(i % 2 ? hi : lo);
    default:
      return static_cast<T>(rng.uniform(lo, hi));
  }
}

int bit_length(int64_t v) {
  uint64_t a = static_cast<uint64_t>(v < 0 ? -v : v);
  int b = 0;
  while (a) ++b, a >>= 1;
  return b;
}

// Per-channel bias and requantisation chosen from the exact bias-free accumulators `sums` of
// that channel (one per output pixel), rotating over three aims by channel:
//  0 "cancel": the bias cancels the sum and the multiplier is about 1, so the output shows the
//    accumulator's low bits (a wrapped lane or a lost product changes it);
//  1 "scale": the shift maps the largest |accumulator| to the top of the output range;
//  2 "edge": the bias pushes the accumulator to the edge of the domain the loader allows.
struct Requant {
  int64_t bias;
  int32_t multiplier, shift;
};

Requant choose_requant(Rng& rng, int aim, int64_t sum_min, int64_t sum_max, int64_t sum_abs_w,
                       bool is16) {
  const int64_t bound = is16 ? kBound16x8 : kBound8x8;
  const int64_t room = bound - 1 - (is16 ? 32768 : 128) * sum_abs_w;  // largest allowed |bias|
  const int out_bits = is16 ? 15 : 7;
  if (room < 0) {  // the case generator itself left the loader's domain
    std::fprintf(stderr, "kernel-equivalence: internal error: sum|w| = %lld exceeds the bound\n",
                 static_cast<long long>(sum_abs_w));
    std::exit(2);
  }
  Requant q;
  q.multiplier = static_cast<int32_t>(rng.uniform(int64_t{1} << 30, (int64_t{1} << 31) - 1));
  if (aim == 0) {
    const int64_t mid = -(sum_min / 2 + sum_max / 2);
    const int64_t jitter = is16 ? 3000 : 40;
    q.bias = std::clamp(mid + rng.uniform(-jitter, jitter), -room, room);
    q.shift = static_cast<int32_t>(rng.uniform(30, 32));
  } else if (aim == 1) {
    q.bias = rng.uniform(-room, room) / (int64_t{1} << rng.uniform(0, 40));
    const int64_t top = std::max(std::abs(sum_min + q.bias), std::abs(sum_max + q.bias));
    q.shift =
        std::clamp(31 + bit_length(top) - out_bits - static_cast<int>(rng.uniform(0, 1)), 30, 62);
  } else {
    // same sign as the larger sum, so |accumulator| reaches the bound
    q.bias = std::abs(sum_max) >= std::abs(sum_min) ? room : -room;
    const int64_t top = std::max(std::abs(sum_min + q.bias), std::abs(sum_max + q.bias));
    q.shift = std::clamp(31 + bit_length(top) - out_bits, 30, 62);
  }
  return q;
}

struct Checker {
  std::vector<const KernelSet*> sets;
  Rng rng{1};
  long cases = 0;
  bool failed = false;

  // want vs got, with canary elements after the output; names the first differing element.
  template <typename T>
  bool same(const char* set, const std::vector<T>& want, const std::vector<T>& got,
            size_t outputs) {
    if (std::memcmp(want.data(), got.data(), want.size() * sizeof(T)) == 0) return true;
    size_t i = 0;
    while (want[i] == got[i]) ++i;
    std::printf(
        "kernel-equivalence: FAILED: kernels '%s' differ from the reference in %s: %s %zu "
        "gives %d, reference %d\n",
        set, g_case, i < outputs ? "output" : "canary past the end, element", i,
        static_cast<int>(got[i]), static_cast<int>(want[i]));
    failed = true;
    return false;
  }

  // is16: int16 activations; w16 (with is16): int16 weights, the 16x16 kernel.
  void fully_connected(uint32_t k, uint32_t n, bool is16, int pattern, bool w16 = false) {
    Guarded<int8_t> w(w16 ? 0 : size_t{n} * k);
    Guarded<int16_t> w2(w16 ? size_t{n} * k : 0);
    for (size_t i = 0; i < w.size(); ++i) w[i] = pattern_weight(rng, pattern, i % k);
    for (size_t i = 0; i < w2.size(); ++i) w2[i] = pattern_weight16(rng, pattern, i % k);
    Guarded<int16_t> x16(is16 ? k : 0);
    Guarded<int8_t> x8(is16 ? 0 : k);
    for (uint32_t i = 0; i < k; ++i) {
      if (is16)
        x16[i] = pattern_input<int16_t>(rng, pattern, i);
      else
        x8[i] = pattern_input<int8_t>(rng, pattern, i);
    }
    std::vector<int64_t> bias64(n);
    std::vector<int32_t> bias32(n), mult(n), shift(n);
    const int rotate = static_cast<int>(rng.uniform(0, 2));
    for (uint32_t r = 0; r < n; ++r) {
      int64_t sum = 0, abs_w = 0;
      for (uint32_t i = 0; i < k; ++i) {
        const int64_t wi = w16 ? int64_t{w2[size_t{r} * k + i]} : int64_t{w[size_t{r} * k + i]};
        sum += wi * (is16 ? int64_t{x16[i]} : int64_t{x8[i]});
        abs_w += wi < 0 ? -wi : wi;
      }
      const Requant q =
          choose_requant(rng, static_cast<int>((r + rotate) % 3), sum, sum, abs_w, is16);
      bias64[r] = q.bias;
      bias32[r] = static_cast<int32_t>(q.bias);
      mult[r] = q.multiplier;
      shift[r] = q.shift;
    }
    FullyConnectedParams p{};
    p.input_elements = k;
    p.output_elements = n;
    p.weights = w16 ? nullptr : w.data();
    p.weights16 = w16 ? w2.data() : nullptr;
    p.bias = is16 ? static_cast<const void*>(bias64.data()) : bias32.data();
    p.multiplier = mult.data();
    p.shift = shift.data();
    const int64_t lo = is16 ? -32768 : -128, hi = is16 ? 32767 : 127;
    p.output_zero_point = is16 ? 0 : static_cast<int32_t>(rng.uniform(-128, 127));
    p.act_min = static_cast<int32_t>(rng.chance(70) ? lo : rng.uniform(lo, 0));
    p.act_max = static_cast<int32_t>(rng.chance(70) ? hi : rng.uniform(p.act_min, hi));
    std::snprintf(g_case, sizeof g_case, "fully_connected_%s K=%u N=%u pattern=%d",
                  w16    ? "16x16"
                  : is16 ? "16x8"
                         : "8x8",
                  k, n, pattern);
    constexpr size_t kCanary = 16;
    if (w16) {
      std::vector<int16_t> want(n + kCanary, 0x5A5A);
      ref::fully_connected_16x16(p, x16.data(), want.data());
      for (const KernelSet* s : sets) {
        std::vector<int16_t> got(n + kCanary, 0x5A5A);
        s->fully_connected_16x16(p, x16.data(), got.data());
        if (!same(s->name, want, got, n)) return;
      }
    } else if (is16) {
      std::vector<int16_t> want(n + kCanary, 0x5A5A);
      ref::fully_connected_16x8(p, x16.data(), want.data());
      for (const KernelSet* s : sets) {
        std::vector<int16_t> got(n + kCanary, 0x5A5A);
        s->fully_connected_16x8(p, x16.data(), got.data());
        if (!same(s->name, want, got, n)) return;
      }
    } else {
      std::vector<int8_t> want(n + kCanary, 0x5A);
      ref::fully_connected_8x8(p, x8.data(), want.data());
      for (const KernelSet* s : sets) {
        std::vector<int8_t> got(n + kCanary, 0x5A);
        s->fully_connected_8x8(p, x8.data(), got.data());
        if (!same(s->name, want, got, n)) return;
      }
    }
    ++cases;
  }

  // Conv2dParams with the geometry set; fills weights, input and requantisation, then compares.
  void conv2d(Conv2dParams p, int pattern) {
    const uint32_t taps = p.kernel_h * p.kernel_w * p.in_c;
    p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
    p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
    Guarded<int8_t> w(size_t{p.out_c} * taps);
    for (size_t i = 0; i < w.size(); ++i) w[i] = pattern_weight(rng, pattern, i % taps);
    Guarded<int8_t> x(size_t{p.in_h} * p.in_w * p.in_c);
    for (size_t i = 0; i < x.size(); ++i) x[i] = pattern_input<int8_t>(rng, pattern, i % p.in_c);
    const int zp_pick = static_cast<int>(rng.uniform(0, 5));
    p.input_zero_point = zp_pick == 0   ? -128
                         : zp_pick == 1 ? 127
                         : zp_pick == 2 ? 0
                                        : static_cast<int32_t>(rng.uniform(-128, 127));
    std::vector<int32_t> bias(p.out_c), mult(p.out_c), shift(p.out_c);
    const int rotate = static_cast<int>(rng.uniform(0, 2));
    for (uint32_t oc = 0; oc < p.out_c; ++oc) {
      const int8_t* wo = w.data() + size_t{oc} * taps;
      int64_t abs_w = 0, sum_min = INT64_MAX, sum_max = INT64_MIN;
      for (uint32_t t = 0; t < taps; ++t) abs_w += std::abs(int64_t{wo[t]});
      for (uint32_t oy = 0; oy < p.out_h; ++oy) {
        for (uint32_t ox = 0; ox < p.out_w; ++ox) {
          int64_t sum = 0;
          for (uint32_t ky = 0; ky < p.kernel_h; ++ky) {
            for (uint32_t kx = 0; kx < p.kernel_w; ++kx) {
              const int64_t iy = int64_t{oy} * p.stride_h + ky - p.pad_h;
              const int64_t ix = int64_t{ox} * p.stride_w + kx - p.pad_w;
              const bool inside = iy >= 0 && iy < p.in_h && ix >= 0 && ix < p.in_w;
              for (uint32_t ic = 0; ic < p.in_c; ++ic) {
                const int64_t xi = inside ? x[static_cast<size_t>((iy * p.in_w + ix) * p.in_c + ic)]
                                          : p.input_zero_point;
                sum += wo[(ky * p.kernel_w + kx) * p.in_c + ic] * xi;
              }
            }
          }
          sum_min = std::min(sum_min, sum);
          sum_max = std::max(sum_max, sum);
        }
      }
      const Requant q =
          choose_requant(rng, static_cast<int>((oc + rotate) % 3), sum_min, sum_max, abs_w, false);
      bias[oc] = static_cast<int32_t>(q.bias);
      mult[oc] = q.multiplier;
      shift[oc] = q.shift;
    }
    p.weights = w.data();
    p.bias = bias.data();
    p.multiplier = mult.data();
    p.shift = shift.data();
    p.output_zero_point = static_cast<int32_t>(rng.uniform(-128, 127));
    p.act_min = static_cast<int32_t>(rng.chance(70) ? -128 : rng.uniform(-128, 0));
    p.act_max = static_cast<int32_t>(rng.chance(70) ? 127 : rng.uniform(p.act_min, 127));
    std::snprintf(g_case, sizeof g_case,
                  "conv2d_8x8 in %ux%ux%u kernel %ux%u stride %u,%u pad %u,%u out_c %u "
                  "input_zero_point %d pattern=%d",
                  p.in_h, p.in_w, p.in_c, p.kernel_h, p.kernel_w, p.stride_h, p.stride_w, p.pad_h,
                  p.pad_w, p.out_c, p.input_zero_point, pattern);
    const size_t outputs = size_t{p.out_h} * p.out_w * p.out_c;
    std::vector<int8_t> want(outputs + 16, 0x5A);
    ref::conv2d_8x8(p, x.data(), want.data());
    for (const KernelSet* s : sets) {
      std::vector<int8_t> got(outputs + 16, 0x5A);
      s->conv2d_8x8(p, x.data(), got.data());
      if (!same(s->name, want, got, outputs)) return;
    }
    ++cases;
  }

  // Table lookups: every int16 input (s16, 513 entries with interpolation) and every int8 input
  // (s8, 256 entries), through random and extreme tables; tables and inputs end at a guard page
  // (a gather past t[512] faults), and lengths 0..40 cover every ragged tail.
  void lookups(int pattern) {
    Guarded<int16_t> t16(513);
    for (size_t i = 0; i < t16.size(); ++i) {
      t16[i] = static_cast<int16_t>(pattern == 0   ? rng.uniform(-32768, 32767)
                                    : pattern == 1 ? (i % 2 ? 32767 : -32768)
                                                   : (i < 256 ? -32768 : 32767));
    }
    Guarded<int16_t> x16(65536);
    for (size_t i = 0; i < x16.size(); ++i) x16[i] = static_cast<int16_t>(int64_t(i) - 32768);
    std::snprintf(g_case, sizeof g_case, "lookup_s16 all 65536 inputs pattern=%d", pattern);
    std::vector<int16_t> want(x16.size() + 16, 0x5A5A);
    ref::lookup_s16(t16.data(), x16.data(), want.data(), x16.size());
    for (const KernelSet* s : sets) {
      std::vector<int16_t> got(x16.size() + 16, 0x5A5A);
      s->lookup_s16(t16.data(), x16.data(), got.data(), x16.size());
      if (!same(s->name, want, got, x16.size())) return;
    }
    for (size_t n = 0; n <= 40; ++n) {
      const int16_t* tail = x16.data() + x16.size() - n;  // ends at the guard page
      std::snprintf(g_case, sizeof g_case, "lookup_s16 last %u inputs pattern=%d",
                    static_cast<unsigned>(n), pattern);
      std::vector<int16_t> expect(n + 16, 0x5A5A);
      ref::lookup_s16(t16.data(), tail, expect.data(), n);
      for (const KernelSet* s : sets) {
        std::vector<int16_t> got(n + 16, 0x5A5A);
        s->lookup_s16(t16.data(), tail, got.data(), n);
        if (!same(s->name, expect, got, n)) return;
      }
    }
    Guarded<int8_t> t8(256);
    for (size_t i = 0; i < t8.size(); ++i) {
      t8[i] = static_cast<int8_t>(pattern == 1 ? (i % 2 ? 127 : -128) : rng.uniform(-128, 127));
    }
    for (size_t n = 0; n <= 256 + 70; n += n < 70 ? 1 : 64) {
      Guarded<int8_t> x8(n);
      for (size_t i = 0; i < n; ++i) x8[i] = static_cast<int8_t>(int64_t(i * 7 % 256) - 128);
      std::snprintf(g_case, sizeof g_case, "lookup_s8 %u inputs pattern=%d",
                    static_cast<unsigned>(n), pattern);
      std::vector<int8_t> expect(n + 16, 0x5A);
      ref::lookup_s8(t8.data(), x8.data(), expect.data(), n);
      for (const KernelSet* s : sets) {
        std::vector<int8_t> got(n + 16, 0x5A);
        s->lookup_s8(t8.data(), x8.data(), got.data(), n);
        if (!same(s->name, expect, got, n)) return;
      }
    }
    ++cases;
  }
};

Conv2dParams geometry(uint32_t h, uint32_t w, uint32_t c, uint32_t kh, uint32_t kw, uint32_t sh,
                      uint32_t sw, uint32_t ph, uint32_t pw, uint32_t out_c) {
  Conv2dParams p{};
  p.in_h = h, p.in_w = w, p.in_c = c;
  p.kernel_h = kh, p.kernel_w = kw;
  p.stride_h = sh, p.stride_w = sw;
  p.pad_h = ph, p.pad_w = pw;
  p.out_c = out_c;
  return p;
}

int usage() {
  std::fprintf(stderr, "usage: dodont-kernel-equivalence-check [--require SET]... [--seed N]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Checker c;
  std::vector<const char*> required;
  uint64_t seed = 20240601;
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
  for (int k = 1; k < kernel_set_count(); ++k) c.sets.push_back(kernel_set(k));
  for (const char* name : required) {
    const bool found = std::any_of(c.sets.begin(), c.sets.end(), [name](const KernelSet* s) {
      return std::strcmp(s->name, name) == 0;
    });
    if (!found) {
      std::fprintf(stderr, "kernel-equivalence: kernel set '%s' is not in this build\n", name);
      return 2;
    }
  }
  if (c.sets.empty()) {
    std::printf("kernel-equivalence: no optimised kernel sets in this build, nothing to compare\n");
    return 0;
  }
  std::signal(SIGSEGV, on_fault);
  std::signal(SIGBUS, on_fault);
  c.rng = Rng(seed);
  const std::clock_t start = std::clock();

  // Fully connected: every K up to 17, ragged K around each SIMD width and around the 16x8
  // kernels' int32 widening blocks (2048, 4096, 8192), and the policy's layer shapes.
  std::vector<uint32_t> ks;
  for (uint32_t k = 1; k <= 17; ++k) ks.push_back(k);
  for (uint32_t k : {23u,   31u,   32u,   33u,   47u,   63u,   64u,   65u,   100u,  127u,  128u,
                     129u,  255u,  256u,  257u,  511u,  512u,  513u,  1023u, 1024u, 1025u, 2047u,
                     2048u, 2049u, 2055u, 4095u, 4096u, 4097u, 4103u, 8192u, 8199u}) {
    ks.push_back(k);
  }
  const uint32_t ns[] = {1, 2, 3, 4, 5, 7, 8, 9, 13};
  // variant 2: 16x16, 1: 16x8, 0: 8x8
  for (int variant = 2; variant >= 0 && !c.failed; --variant) {
    const bool is16 = variant >= 1, w16 = variant == 2;
    for (uint32_t k : ks) {
      for (int pattern = 0; pattern < kPatterns && !c.failed; ++pattern) {
        // deep layers: fewer rows, still covering the 4-row blocks and the 1-row tail
        const uint32_t n = ns[c.rng.uniform(0, k > 1100 ? 5 : 8)];
        c.fully_connected(k, n, is16, pattern, w16);
      }
    }
    // random shapes and patterns, every tenth one deep
    for (int trial = 0; trial < 300 && !c.failed; ++trial) {
      const uint32_t k = static_cast<uint32_t>(c.rng.uniform(1, trial % 10 ? 300 : 5000));
      const uint32_t n = static_cast<uint32_t>(c.rng.uniform(1, trial % 10 ? 40 : 6));
      c.fully_connected(k, n, is16, static_cast<int>(c.rng.uniform(0, kPatterns - 1)), w16);
    }
    // the policy MLP's layers (100 -> 1024, 1024 -> 1024 -> 20)
    if (!c.failed) c.fully_connected(100, 1024, is16, 0, w16);
    if (!c.failed) c.fully_connected(1024, 1024, is16, 3, w16);
    if (!c.failed) c.fully_connected(1024, 20, is16, 0, w16);
  }
  // Conv2d: the CNN scorer's layers, then random geometry: ragged channel counts, strides,
  // padding wider than the kernel (windows entirely in the padding), 1-pixel images.
  if (!c.failed) c.conv2d(geometry(64, 64, 4, 8, 8, 4, 4, 0, 0, 32), 0);
  if (!c.failed) c.conv2d(geometry(15, 15, 32, 4, 4, 2, 2, 0, 0, 64), 0);
  if (!c.failed) c.conv2d(geometry(6, 6, 64, 3, 3, 1, 1, 1, 1, 64), 3);
  if (!c.failed) c.conv2d(geometry(6, 6, 64, 3, 3, 1, 1, 0, 0, 64), 1);
  const uint32_t channels[] = {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 24, 31, 32, 33, 48, 64, 65};
  const uint32_t out_channels[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 16, 17, 33};
  for (int trial = 0; trial < 1500 && !c.failed; ++trial) {
    const uint32_t kh = static_cast<uint32_t>(c.rng.uniform(1, 6));
    const uint32_t kw = static_cast<uint32_t>(c.rng.uniform(1, 6));
    const uint32_t ph = static_cast<uint32_t>(c.rng.uniform(0, kh));
    const uint32_t pw = static_cast<uint32_t>(c.rng.uniform(0, kw));
    const uint32_t h = static_cast<uint32_t>(c.rng.uniform(kh > 2 * ph ? kh - 2 * ph : 1, 10));
    const uint32_t w = static_cast<uint32_t>(c.rng.uniform(kw > 2 * pw ? kw - 2 * pw : 1, 10));
    const uint32_t ic = channels[c.rng.uniform(0, 17)];
    const uint32_t oc = out_channels[c.rng.uniform(0, 12)];
    const uint32_t sh = static_cast<uint32_t>(c.rng.uniform(1, 4));
    const uint32_t sw = static_cast<uint32_t>(c.rng.uniform(1, 4));
    c.conv2d(geometry(h, w, ic, kh, kw, sh, sw, ph, pw, oc), trial % kPatterns);
  }
  for (int pattern = 0; pattern < 3 && !c.failed; ++pattern) c.lookups(pattern);
  if (c.failed) return 1;
  std::printf("kernel-equivalence: %ld cases, every set equal to the reference:", c.cases);
  for (const KernelSet* s : c.sets) std::printf(" %s", s->name);
  std::printf(" (seed %llu, %.1f s CPU)\n", static_cast<unsigned long long>(seed),
              static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC);
  return 0;
}
