// The kernel-equivalence cases (see kernel_equivalence.h). Two generators: the guarded sweep
// drives accumulators to the edge of the loader's domain (2^47 for 16x8, 2^31 for 8x8) with biases
// that cancel huge partial sums, so a lane overflow shows in the output; the other groups walk
// fixed shape grids (K up to 20000, 8x8 rows deep enough that the VNNI kernels' int32 partial sums
// wrap) with random requantisation and values random or at the extremes. Each group keeps the seed
// its cases were written with, so they are the cases the gtest and the check ran before sharing.
#include "kernel_equivalence.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "dodont/splitmix64.h"
#include "kernels/reference/conv2d_8x8.h"
#include "kernels/reference/elementwise.h"
#include "kernels/reference/fully_connected.h"

namespace dodont::equivalence {
namespace {

constexpr int64_t kBound16x8 = int64_t{1} << 47;  // |bias| + 32768 sum|w| < 2^47 (FORMAT.md §7)
constexpr int64_t kBound8x8 = int64_t{1} << 31;   // |bias| + 128 sum|w| < 2^31

using Rng = SplitMix64;

bool chance(Rng& rng, int percent) {
  return rng.uniform(0, 99) < percent;
}

// The case being run: in failure lines, and printed if a kernel faults.
char g_case[256] = "setup";

void on_fault(int) {
  const char head[] = "kernel-equivalence: FAILED: fault (read or write outside a buffer) in ";
  [[maybe_unused]] ssize_t r = write(2, head, sizeof head - 1);
  r = write(2, g_case, std::strlen(g_case));
  r = write(2, "\n", 1);
  _exit(1);
}

// A bug of the case generator, not of a kernel: status 2, as for bad arguments.
[[noreturn]] void internal_error(const char* what) {
  std::fprintf(stderr, "kernel-equivalence: internal error: %s\n", what);
  std::exit(2);
}

// n elements that end where an inaccessible page begins; movable, so a case can own its buffers.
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
  Guarded(Guarded&& o) noexcept
      : n_(std::exchange(o.n_, 0)),
        bytes_(std::exchange(o.bytes_, 0)),
        base_(std::exchange(o.base_, nullptr)),
        data_(std::exchange(o.data_, nullptr)) {}
  ~Guarded() {
    if (base_) munmap(base_, bytes_);
  }
  Guarded& operator=(Guarded&& o) noexcept {  // o unmaps what this held
    std::swap(n_, o.n_);
    std::swap(bytes_, o.bytes_);
    std::swap(base_, o.base_);
    std::swap(data_, o.data_);
    return *this;
  }
  Guarded(const Guarded&) = delete;
  Guarded& operator=(const Guarded&) = delete;
  T* data() { return data_; }
  const T* data() const { return data_; }
  T& operator[](size_t i) { return data_[i]; }
  size_t size() const { return n_; }

 private:
  size_t n_, bytes_;
  unsigned char* base_;
  T* data_;
};

struct Checker {
  Checker(const std::vector<const KernelSet*>& s, uint64_t seed) : sets(s), rng(seed) {}

  const std::vector<const KernelSet*>& sets;
  Rng rng;
  long cases = 0;
  std::string failure;

  bool failed() const { return !failure.empty(); }

  // want vs got, with canary elements after the output; names the first differing element.
  template <typename T>
  bool same(const char* set, const std::vector<T>& want, const std::vector<T>& got,
            size_t outputs) {
    if (std::memcmp(want.data(), got.data(), want.size() * sizeof(T)) == 0) return true;
    size_t i = 0;
    while (want[i] == got[i]) ++i;
    char line[512];
    std::snprintf(line, sizeof line,
                  "kernels '%s' differ from the reference in %s: %s %zu gives %d, reference %d",
                  set, g_case, i < outputs ? "output" : "canary past the end, element", i,
                  static_cast<int>(got[i]), static_cast<int>(want[i]));
    failure = line;
    return false;
  }

  // reference(out) then run(set, out) for every set, each into `outputs` elements and a canary.
  // A set's outputs start as the complement of the reference's, so one it leaves unwritten differs.
  template <typename T, typename Reference, typename Run>
  bool compare(size_t outputs, Reference reference, Run run) {
    constexpr size_t kCanary = 16;
    std::vector<T> want(outputs + kCanary, static_cast<T>(sizeof(T) == 2 ? 0x5A5A : 0x5A));
    reference(want.data());
    for (const KernelSet* s : sets) {
      std::vector<T> got = want;
      for (size_t i = 0; i < outputs; ++i) got[i] = static_cast<T>(~want[i]);
      run(*s, got.data());
      if (!same(s->name, want, got, outputs)) return false;
    }
    ++cases;
    return true;
  }

  // int16 activations: the 16x16 kernel when the weights are int16, else 16x8.
  bool fully_connected(const FullyConnectedParams& p, const int16_t* x) {
    if (p.weights16) {
      return compare<int16_t>(
          p.output_elements, [&](int16_t* y) { ref::fully_connected_16x16(p, x, y); },
          [&](const KernelSet& s, int16_t* y) { s.fully_connected_16x16(p, x, y); });
    }
    if (!compare<int16_t>(
            p.output_elements, [&](int16_t* y) { ref::fully_connected_16x8(p, x, y); },
            [&](const KernelSet& s, int16_t* y) { s.fully_connected_16x8(p, x, y); })) {
      return false;
    }
    return fully_connected_blocked(p, x);
  }
  // Every 16x8 case again with its weights packed s8_blocked (format 1.2, padding zero and a
  // guard page right after it): the blocked reference and every set's blocked kernel must give the
  // row-major reference's bytes.
  bool fully_connected_blocked(const FullyConnectedParams& p, const int16_t* x) {
    const uint32_t k = p.input_elements, n = p.output_elements;
    Guarded<int8_t> packed(static_cast<size_t>(format::blocked_bytes(n, k)));
    format::pack_blocked(p.weights, n, k, packed.data());
    FullyConnectedParams b = p;
    b.weights = nullptr;
    b.weights_blocked = packed.data();
    std::strncat(g_case, " s8_blocked", sizeof g_case - std::strlen(g_case) - 1);
    std::vector<int16_t> row_major(n), blocked(n);
    ref::fully_connected_16x8(p, x, row_major.data());
    ref::fully_connected_16x8_blocked(b, x, blocked.data());
    if (!same("reference (s8_blocked)", row_major, blocked, n)) return false;
    return compare<int16_t>(
        n, [&](int16_t* y) { ref::fully_connected_16x8(p, x, y); },
        [&](const KernelSet& s, int16_t* y) { s.fully_connected_16x8_blocked(b, x, y); });
  }
  bool fully_connected(const FullyConnectedParams& p, const int8_t* x) {
    return compare<int8_t>(
        p.output_elements, [&](int8_t* y) { ref::fully_connected_8x8(p, x, y); },
        [&](const KernelSet& s, int8_t* y) { s.fully_connected_8x8(p, x, y); });
  }

  bool conv(const Conv2dParams& p, const int8_t* x) {
    return compare<int8_t>(
        size_t{p.out_h} * p.out_w * p.out_c, [&](int8_t* y) { ref::conv2d_8x8(p, x, y); },
        [&](const KernelSet& s, int8_t* y) { s.conv2d_8x8(p, x, y); });
  }

  template <typename T>
  bool lookup(const T* table, const T* x, size_t n) {
    if constexpr (sizeof(T) == 2) {
      return compare<T>(
          n, [&](T* y) { ref::lookup_s16(table, x, y, n); },
          [&](const KernelSet& s, T* y) { s.lookup_s16(table, x, y, n); });
    } else {
      return compare<T>(
          n, [&](T* y) { ref::lookup_s8(table, x, y, n); },
          [&](const KernelSet& s, T* y) { s.lookup_s8(table, x, y, n); });
    }
  }
};

// --- The guarded sweep: value patterns and requantisation aimed at the accumulator bounds.

// Value patterns: 0 random; 1 every product at +max (w -127, x min); 2 every product at -max
// (w +127, x min); 3 random signs at the extremes; 4 alternating signs, products all +max.
constexpr int kPatterns = 5;

// W = int8_t: weights at +-127; int16_t (16x16): the same patterns at +-32767 (a vpmaddwd pair
// then reaches 2^31 - 2^16).
template <typename W>
W pattern_weight(Rng& rng, int pattern, size_t i) {
  constexpr int64_t max = sizeof(W) == 2 ? 32767 : 127;
  switch (pattern) {
    case 1:
      return static_cast<W>(-max);
    case 2:
      return static_cast<W>(max);
    case 3:
      return static_cast<W>(chance(rng, 50) ? max : -max);
    case 4:
      return static_cast<W>(i % 2 ? max : -max);
    default:
      return static_cast<W>(rng.uniform(-max, max));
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
      return static_cast<T>(chance(rng, 50) ? lo : hi);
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
  if (room < 0) internal_error("sum|w| exceeds the accumulator bound");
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

// is16: int16 activations; w16 (with is16): int16 weights, the 16x16 kernel.
void guarded_fully_connected(Checker& c, uint32_t k, uint32_t n, bool is16, int pattern, bool w16) {
  Rng& rng = c.rng;
  Guarded<int8_t> w(w16 ? 0 : size_t{n} * k);
  Guarded<int16_t> w2(w16 ? size_t{n} * k : 0);
  for (size_t i = 0; i < w.size(); ++i) w[i] = pattern_weight<int8_t>(rng, pattern, i % k);
  for (size_t i = 0; i < w2.size(); ++i) w2[i] = pattern_weight<int16_t>(rng, pattern, i % k);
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
  p.act_min = static_cast<int32_t>(chance(rng, 70) ? lo : rng.uniform(lo, 0));
  p.act_max = static_cast<int32_t>(chance(rng, 70) ? hi : rng.uniform(p.act_min, hi));
  std::snprintf(g_case, sizeof g_case, "fully_connected_%s K=%u N=%u pattern=%d",
                w16    ? "16x16"
                : is16 ? "16x8"
                       : "8x8",
                k, n, pattern);
  if (is16)
    c.fully_connected(p, x16.data());
  else
    c.fully_connected(p, x8.data());
}

// Conv2dParams with the geometry set; fills weights, input and requantisation, then compares.
void guarded_conv2d(Checker& c, Conv2dParams p, int pattern) {
  Rng& rng = c.rng;
  const uint32_t taps = p.kernel_h * p.kernel_w * p.in_c;
  p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
  p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
  Guarded<int8_t> w(size_t{p.out_c} * taps);
  for (size_t i = 0; i < w.size(); ++i) w[i] = pattern_weight<int8_t>(rng, pattern, i % taps);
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
  p.act_min = static_cast<int32_t>(chance(rng, 70) ? -128 : rng.uniform(-128, 0));
  p.act_max = static_cast<int32_t>(chance(rng, 70) ? 127 : rng.uniform(p.act_min, 127));
  std::snprintf(g_case, sizeof g_case,
                "conv2d_8x8 in %ux%ux%u kernel %ux%u stride %u,%u pad %u,%u out_c %u "
                "input_zero_point %d pattern=%d",
                p.in_h, p.in_w, p.in_c, p.kernel_h, p.kernel_w, p.stride_h, p.stride_w, p.pad_h,
                p.pad_w, p.out_c, p.input_zero_point, pattern);
  c.conv(p, x.data());
}

// Table lookups: every int16 input (s16, 513 entries with interpolation) and every int8 input
// (s8, 256 entries), through random and extreme tables; tables and inputs end at a guard page
// (a gather past t[512] faults), and lengths 0..40 cover every ragged tail.
void guarded_lookups(Checker& c, int pattern) {
  Rng& rng = c.rng;
  Guarded<int16_t> t16(513);
  for (size_t i = 0; i < t16.size(); ++i) {
    t16[i] = static_cast<int16_t>(pattern == 0   ? rng.uniform(-32768, 32767)
                                  : pattern == 1 ? (i % 2 ? 32767 : -32768)
                                                 : (i < 256 ? -32768 : 32767));
  }
  Guarded<int16_t> x16(65536);
  for (size_t i = 0; i < x16.size(); ++i) x16[i] = static_cast<int16_t>(int64_t(i) - 32768);
  std::snprintf(g_case, sizeof g_case, "lookup_s16 all 65536 inputs pattern=%d", pattern);
  if (!c.lookup(t16.data(), x16.data(), x16.size())) return;
  for (size_t n = 0; n <= 40; ++n) {
    const int16_t* tail = x16.data() + x16.size() - n;  // ends at the guard page
    std::snprintf(g_case, sizeof g_case, "lookup_s16 last %u inputs pattern=%d",
                  static_cast<unsigned>(n), pattern);
    if (!c.lookup(t16.data(), tail, n)) return;
  }
  Guarded<int8_t> t8(256);
  for (size_t i = 0; i < t8.size(); ++i) {
    t8[i] = static_cast<int8_t>(pattern == 1 ? (i % 2 ? 127 : -128) : rng.uniform(-128, 127));
  }
  for (size_t n = 0; n <= 256 + 70; n += n < 70 ? 1 : 64) {
    Guarded<int8_t> x8(n);
    for (size_t i = 0; i < n; ++i) x8[i] = static_cast<int8_t>(int64_t(i * 7 % 256) - 128);
    std::snprintf(g_case, sizeof g_case, "lookup_s8 %u inputs pattern=%d", static_cast<unsigned>(n),
                  pattern);
    if (!c.lookup(t8.data(), x8.data(), n)) return;
  }
}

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

// Fully connected: every K up to 17, ragged K around each SIMD width and around the 16x8 kernels'
// int32 widening blocks (2048, 4096, 8192), and the policy's layer shapes. Conv2d: the CNN
// scorer's layers, then random geometry: ragged channel counts, strides, padding wider than the
// kernel (windows entirely in the padding), 1-pixel images. Then the lookups.
void guarded_sweep(Checker& c) {
  std::vector<uint32_t> ks;
  for (uint32_t k = 1; k <= 17; ++k) ks.push_back(k);
  for (uint32_t k : {23u,   31u,   32u,   33u,   47u,   63u,   64u,   65u,   100u,  127u,  128u,
                     129u,  255u,  256u,  257u,  511u,  512u,  513u,  1023u, 1024u, 1025u, 2047u,
                     2048u, 2049u, 2055u, 4095u, 4096u, 4097u, 4103u, 8192u, 8199u}) {
    ks.push_back(k);
  }
  const uint32_t ns[] = {1, 2, 3, 4, 5, 7, 8, 9, 13};
  // variant 2: 16x16, 1: 16x8, 0: 8x8
  for (int variant = 2; variant >= 0 && !c.failed(); --variant) {
    const bool is16 = variant >= 1, w16 = variant == 2;
    for (uint32_t k : ks) {
      for (int pattern = 0; pattern < kPatterns && !c.failed(); ++pattern) {
        // deep layers: fewer rows, still covering the 4-row blocks and the 1-row tail
        const uint32_t n = ns[c.rng.uniform(0, k > 1100 ? 5 : 8)];
        guarded_fully_connected(c, k, n, is16, pattern, w16);
      }
    }
    // random shapes and patterns, every tenth one deep
    for (int trial = 0; trial < 300 && !c.failed(); ++trial) {
      const uint32_t k = static_cast<uint32_t>(c.rng.uniform(1, trial % 10 ? 300 : 5000));
      const uint32_t n = static_cast<uint32_t>(c.rng.uniform(1, trial % 10 ? 40 : 6));
      guarded_fully_connected(c, k, n, is16, static_cast<int>(c.rng.uniform(0, kPatterns - 1)),
                              w16);
    }
    // the policy MLP's layers (100 -> 1024, 1024 -> 1024 -> 20)
    if (!c.failed()) guarded_fully_connected(c, 100, 1024, is16, 0, w16);
    if (!c.failed()) guarded_fully_connected(c, 1024, 1024, is16, 3, w16);
    if (!c.failed()) guarded_fully_connected(c, 1024, 20, is16, 0, w16);
  }
  if (!c.failed()) guarded_conv2d(c, geometry(64, 64, 4, 8, 8, 4, 4, 0, 0, 32), 0);
  if (!c.failed()) guarded_conv2d(c, geometry(15, 15, 32, 4, 4, 2, 2, 0, 0, 64), 0);
  if (!c.failed()) guarded_conv2d(c, geometry(6, 6, 64, 3, 3, 1, 1, 1, 1, 64), 3);
  if (!c.failed()) guarded_conv2d(c, geometry(6, 6, 64, 3, 3, 1, 1, 0, 0, 64), 1);
  const uint32_t channels[] = {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 24, 31, 32, 33, 48, 64, 65};
  const uint32_t out_channels[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 16, 17, 33};
  for (int trial = 0; trial < 1500 && !c.failed(); ++trial) {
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
    guarded_conv2d(c, geometry(h, w, ic, kh, kw, sh, sw, ph, pw, oc), trial % kPatterns);
  }
  for (int pattern = 0; pattern < 3 && !c.failed(); ++pattern) guarded_lookups(c, pattern);
}

// --- The grids: random requantisation, values random or at the extremes.

struct FcCase {
  Guarded<int8_t> weights{0};
  Guarded<int16_t> weights16{0};
  std::vector<int64_t> bias64;
  std::vector<int32_t> bias32, mult, shift;
  FullyConnectedParams p{};
};

// extreme = 0: random; 1: all weights and inputs at the positive extreme; 2: alternating signs.
FcCase make_fc(Rng& rng, uint32_t k, uint32_t n, bool is16, int extreme) {
  FcCase c;
  c.weights = Guarded<int8_t>(size_t{n} * k);
  for (size_t i = 0; i < c.weights.size(); ++i) {
    c.weights[i] = extreme == 1   ? int8_t{-127}
                   : extreme == 2 ? int8_t(i % 2 ? 127 : -127)
                                  : int8_t(rng.uniform(-127, 127));
  }
  c.bias64.resize(n);
  c.bias32.resize(n);
  c.mult.resize(n);
  c.shift.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    c.bias64[i] = rng.uniform(-(int64_t{1} << 40), int64_t{1} << 40) / (extreme ? 1024 : 1);
    c.bias32[i] = static_cast<int32_t>(rng.uniform(-100000, 100000));
    c.mult[i] = static_cast<int32_t>(rng.uniform(int64_t{1} << 30, (int64_t{1} << 31) - 1));
    c.shift[i] = static_cast<int32_t>(rng.uniform(is16 ? 36 : 34, is16 ? 50 : 44));
  }
  c.p.input_elements = k;
  c.p.output_elements = n;
  c.p.weights = c.weights.data();
  c.p.bias = is16 ? static_cast<const void*>(c.bias64.data()) : c.bias32.data();
  c.p.multiplier = c.mult.data();
  c.p.shift = c.shift.data();
  c.p.output_zero_point = is16 ? 0 : static_cast<int32_t>(rng.uniform(-128, 127));
  c.p.act_min = is16 ? -32768 : -128;
  c.p.act_max = is16 ? 32767 : 127;
  return c;
}

// A 16x16 case: the 16x8 case's bias and requantisation with int16 weights in [-32767, 32767]
// (extreme 1: all at -32767, so every vpmaddwd pair meets -32767 * -32768 twice: 2^31 - 2^16).
// Biases are scaled down so that deep rows stay inside the loader's 2^47 accumulator bound.
FcCase make_fc16x16(Rng& rng, uint32_t k, uint32_t n, int extreme) {
  FcCase c = make_fc(rng, k, n, true, extreme);
  c.weights16 = Guarded<int16_t>(size_t{n} * k);
  for (size_t i = 0; i < c.weights16.size(); ++i) {
    c.weights16[i] = extreme == 1   ? int16_t{-32767}
                     : extreme == 2 ? int16_t(i % 2 ? 32767 : -32767)
                                    : int16_t(rng.uniform(-32767, 32767));
  }
  for (uint32_t i = 0; i < n; ++i) c.shift[i] = static_cast<int32_t>(rng.uniform(44, 58));
  c.p.weights = nullptr;
  c.p.weights16 = c.weights16.data();
  return c;
}

template <typename T>
Guarded<T> random_input(Rng& rng, size_t k, int extreme) {
  Guarded<T> x(k);
  const int64_t lo = sizeof(T) == 2 ? -32768 : -128, hi = sizeof(T) == 2 ? 32767 : 127;
  for (size_t i = 0; i < k; ++i)
    x[i] = static_cast<T>(extreme == 1   ? lo
                          : extreme == 2 ? (i % 2 ? lo : hi)
                                         : rng.uniform(lo, hi));
  return x;
}

enum class Fc { k16x8, k16x16, k8x8 };

// One grid case: weights and requantisation (make_fc, or make_fc16x16), then the input.
bool grid_fc(Checker& c, Fc kernel, uint32_t k, uint32_t n, int extreme) {
  const char* name = kernel == Fc::k16x8 ? "16x8" : kernel == Fc::k16x16 ? "16x16" : "8x8";
  std::snprintf(g_case, sizeof g_case, "fully_connected_%s k=%u n=%u extreme=%d", name, k, n,
                extreme);
  const FcCase f = kernel == Fc::k16x16 ? make_fc16x16(c.rng, k, n, extreme)
                                        : make_fc(c.rng, k, n, kernel == Fc::k16x8, extreme);
  if (kernel == Fc::k8x8)
    return c.fully_connected(f.p, random_input<int8_t>(c.rng, k, extreme).data());
  return c.fully_connected(f.p, random_input<int16_t>(c.rng, k, extreme).data());
}

// Every K of ks with every N of ns at each extreme.
template <size_t NK, size_t NN>
void grid(Checker& c, Fc kernel, const uint32_t (&ks)[NK], const uint32_t (&ns)[NN]) {
  for (uint32_t k : ks) {
    for (uint32_t n : ns) {
      for (int extreme = 0; extreme < 3; ++extreme) {
        if (!grid_fc(c, kernel, k, n, extreme)) return;
      }
    }
  }
}

// Shapes: tiny, ragged, the policy's, and deep enough to cross every int32 widening boundary.
void fully_connected_16x8(Checker& c) {
  const uint32_t ks[] = {1,  3,  7,   15,  16,  17,  31,  33,   63,   64,
                         65, 85, 127, 255, 256, 257, 513, 1024, 1031, 4099};
  const uint32_t ns[] = {1, 2, 3, 5, 12, 17, 64};
  grid(c, Fc::k16x8, ks, ns);
}

// Odd K, K around and between the vector widths (8 NEON, 16 AVX2, 32 AVX-512), deep rows; then
// random shapes.
void fully_connected_16x16(Checker& c) {
  const uint32_t ks[] = {1,  2,  3,  7,  8,  9,   15,  16,  17,  23,   31,   32,   33,
                         47, 63, 64, 65, 85, 127, 255, 256, 257, 1031, 4099, 8192, 8193};
  const uint32_t ns[] = {1, 2, 3, 4, 5, 12, 17, 64, 65};
  grid(c, Fc::k16x16, ks, ns);
  for (int trial = 0; trial < 200 && !c.failed(); ++trial) {
    const uint32_t k = static_cast<uint32_t>(c.rng.uniform(1, 700));
    const uint32_t n = static_cast<uint32_t>(c.rng.uniform(1, 140));
    grid_fc(c, Fc::k16x16, k, n, trial % 3);
  }
}

void fully_connected_8x8(Checker& c) {
  const uint32_t ks[] = {1, 3, 15, 16, 17, 31, 32, 33, 63, 64, 65, 100, 256, 1024, 1031, 4099};
  const uint32_t ns[] = {1, 2, 3, 7, 16, 33};
  grid(c, Fc::k8x8, ks, ns);
}

// A conv2d case from a geometry with out_h and out_w set: weights, bias and requantisation from
// make_fc, the input after them (the order the draws have always had).
bool conv_from_fc(Checker& c, Conv2dParams& p, int extreme, const FcCase& f) {
  p.weights = f.weights.data();
  p.bias = f.bias32.data();
  p.multiplier = f.mult.data();
  p.shift = f.shift.data();
  p.output_zero_point = f.p.output_zero_point;
  const Guarded<int8_t> x = random_input<int8_t>(c.rng, size_t{p.in_h} * p.in_w * p.in_c, extreme);
  std::snprintf(g_case, sizeof g_case,
                "conv2d_8x8 %ux%ux%u k%ux%u s%u,%u p%u,%u -> %u act_min %d extreme=%d", p.in_h,
                p.in_w, p.in_c, p.kernel_h, p.kernel_w, p.stride_h, p.stride_w, p.pad_h, p.pad_w,
                p.out_c, p.act_min, extreme);
  return c.conv(p, x.data());
}

void conv2d_8x8(Checker& c) {
  Rng& rng = c.rng;
  for (int trial = 0; trial < 120; ++trial) {
    Conv2dParams p{};
    p.in_h = static_cast<uint32_t>(rng.uniform(1, 20));
    p.in_w = static_cast<uint32_t>(rng.uniform(1, 20));
    p.in_c = static_cast<uint32_t>(rng.uniform(1, 40));
    p.kernel_h = static_cast<uint32_t>(rng.uniform(1, 5));
    p.kernel_w = static_cast<uint32_t>(rng.uniform(1, 5));
    p.stride_h = static_cast<uint32_t>(rng.uniform(1, 3));
    p.stride_w = static_cast<uint32_t>(rng.uniform(1, 3));
    p.pad_h = static_cast<uint32_t>(rng.uniform(0, 2));
    p.pad_w = static_cast<uint32_t>(rng.uniform(0, 2));
    if (p.in_h + 2 * p.pad_h < p.kernel_h || p.in_w + 2 * p.pad_w < p.kernel_w) continue;
    p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
    p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
    p.out_c = static_cast<uint32_t>(rng.uniform(1, 40));
    p.input_zero_point = static_cast<int32_t>(rng.uniform(-128, 127));
    const int extreme = trial % 3;
    const uint64_t taps = uint64_t{p.kernel_h} * p.kernel_w * p.in_c;
    const FcCase f = make_fc(rng, static_cast<uint32_t>(taps), p.out_c, false, extreme);
    p.act_min = static_cast<int32_t>(rng.uniform(-128, 0));
    p.act_max = 127;
    if (!conv_from_fc(c, p, extreme, f)) return;
  }
}

// Right at and past the int32 widening boundaries of the 16x8 kernels (AVX2: 256 x 16 terms per
// block, AVX-512: 256 x 32) with every term at its extreme, and many rows (several row blocks).
void fully_connected_16x8_deep_extremes(Checker& c) {
  const uint32_t ks[] = {4095, 4096, 4097, 4111, 8191, 8192, 8193, 8223, 16385, 20000};
  for (uint32_t k : ks) {
    for (int extreme = 1; extreme < 3; ++extreme) {
      if (!grid_fc(c, Fc::k16x8, k, k % 2 ? 5 : 3, extreme)) return;
    }
  }
  for (uint32_t n : {65u, 130u, 257u}) {
    if (!grid_fc(c, Fc::k16x8, 85, n, 0)) return;
  }
}

// 8x8 rows so deep that the VNNI kernels' unsigned-activation sums (x + 128) wrap int32 although
// the true accumulator stays inside the loader's bound |bias| + 128 * sum|w| < 2^31.
void fully_connected_8x8_deep_wrapping(Checker& c) {
  for (uint32_t k : {66000u, 100001u}) {
    for (int pattern = 0; pattern < 3; ++pattern) {
      const uint32_t n = 5;
      FcCase f = make_fc(c.rng, k, n, false, 0);
      Guarded<int8_t> x(k);
      for (uint32_t i = 0; i < k; ++i) {
        // 0: w = -127, x = 127 (flipped sum -> -2^31 - ...); 1: w = 127, x = 127; 2: x = -128
        f.weights[i] = static_cast<int8_t>(pattern == 0 ? -127 : 127);
        x[i] = static_cast<int8_t>(pattern == 2 ? -128 : 127);
      }
      for (size_t i = k; i < f.weights.size(); ++i) f.weights[i] = f.weights[i % k];
      if (int64_t{128} * 127 * k + 100000 >= int64_t{1} << 31)
        internal_error("8x8 row deeper than the accumulator bound");
      std::snprintf(g_case, sizeof g_case, "fully_connected_8x8 k=%u n=%u pattern=%d", k, n,
                    pattern);
      if (!c.fully_connected(f.p, x.data())) return;
    }
  }
  for (uint32_t n : {65u, 130u, 257u}) {
    if (!grid_fc(c, Fc::k8x8, 1024, n, 0)) return;
  }
}

// The CNN scorer's layer shapes (valid, k4 s2), more output channels than one block, and patches
// deeper than the kernels' patch buffer (8192 taps), with and without padding; for the AVX-512
// channel-lane path: 1, 2 and 4 channel vectors, partly empty blocks, padded windows.
void conv2d_8x8_scorer_shapes_and_deep_patches(Checker& c) {
  struct Shape {
    uint32_t h, w, c, k, stride, pad, out_c;
  };
  const Shape shapes[] = {
      {20, 20, 6, 4, 2, 0, 32},  {14, 14, 32, 4, 2, 0, 64}, {6, 6, 128, 4, 2, 0, 256},
      {7, 5, 33, 3, 1, 1, 70},   {5, 6, 530, 4, 2, 1, 6},   {4, 4, 1100, 4, 1, 0, 3},
      {3, 3, 7, 3, 1, 1, 131},   {9, 9, 8, 3, 1, 1, 40},    {10, 10, 4, 4, 2, 2, 17},
      {12, 12, 16, 3, 1, 1, 64}, {6, 6, 128, 4, 1, 0, 20},  {8, 8, 36, 3, 1, 1, 200}};
  for (const Shape& sh : shapes) {
    for (int extreme = 0; extreme < 3; ++extreme) {
      Conv2dParams p =
          geometry(sh.h, sh.w, sh.c, sh.k, sh.k, sh.stride, sh.stride, sh.pad, sh.pad, sh.out_c);
      p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
      p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
      p.input_zero_point = extreme == 1 ? -128 : static_cast<int32_t>(c.rng.uniform(-128, 127));
      const FcCase f = make_fc(c.rng, sh.k * sh.k * sh.c, p.out_c, false, extreme);
      p.act_min = -128;
      p.act_max = 127;
      if (!conv_from_fc(c, p, extreme, f)) return;
    }
  }
}

// Every int16 input through random and extreme 513-entry tables (steepest slopes both ways,
// +-32768 deltas), at every start offset and length up to 40 (ragged tails of every width).
void lookup_s16_all_inputs(Checker& c) {
  Guarded<int16_t> x(65536);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<int16_t>(int64_t(i) - 32768);
  for (int pattern = 0; pattern < 3; ++pattern) {
    Guarded<int16_t> table(513);
    for (size_t i = 0; i < table.size(); ++i) {
      table[i] = static_cast<int16_t>(pattern == 0   ? c.rng.uniform(-32768, 32767)
                                      : pattern == 1 ? (i % 2 ? 32767 : -32768)
                                                     : (i < 256 ? -32768 : 32767));
    }
    std::snprintf(g_case, sizeof g_case, "lookup_s16 all inputs pattern=%d", pattern);
    if (!c.lookup(table.data(), x.data(), x.size())) return;
    for (size_t start = 0; start < 17; ++start) {
      for (size_t n = 0; n <= 40; ++n) {
        std::snprintf(g_case, sizeof g_case, "lookup_s16 start=%u n=%u pattern=%d",
                      static_cast<unsigned>(start), static_cast<unsigned>(n), pattern);
        if (!c.lookup(table.data(), x.data() + 1000 + start, n)) return;
      }
    }
  }
}

void lookup_s8_all_inputs(Checker& c) {
  Guarded<int8_t> table(256);
  for (size_t i = 0; i < table.size(); ++i)
    table[i] = static_cast<int8_t>(c.rng.uniform(-128, 127));
  Guarded<int8_t> x(256 * 3 + 5);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<int8_t>(int64_t(i * 7 % 256) - 128);
  for (size_t n = 0; n <= x.size(); n += n < 70 ? 1 : 37) {
    std::snprintf(g_case, sizeof g_case, "lookup_s8 n=%u", static_cast<unsigned>(n));
    if (!c.lookup(table.data(), x.data(), n)) return;
  }
}

struct Group {
  const char* name;
  uint64_t seed;  // the seeds the cases were first written with
  void (*run)(Checker&);
};

const Group kGroups[] = {
    {"GuardedSweep", 20240601, guarded_sweep},
    {"FullyConnected16x8", 100, fully_connected_16x8},
    {"FullyConnected16x16", 600, fully_connected_16x16},
    {"FullyConnected8x8", 200, fully_connected_8x8},
    {"Conv2d8x8", 300, conv2d_8x8},
    {"FullyConnected16x8DeepExtremes", 400, fully_connected_16x8_deep_extremes},
    {"FullyConnected8x8DeepWrapping", 500, fully_connected_8x8_deep_wrapping},
    {"Conv2d8x8ScorerShapesAndDeepPatches", 600, conv2d_8x8_scorer_shapes_and_deep_patches},
    {"LookupS16AllInputs", 700, lookup_s16_all_inputs},
    {"LookupS8AllInputs", 800, lookup_s8_all_inputs},
};

}  // namespace

int group_count() {
  return static_cast<int>(sizeof kGroups / sizeof kGroups[0]);
}

const char* group_name(int group) {
  return kGroups[group].name;
}

std::vector<const KernelSet*> optimised_sets() {
  std::vector<const KernelSet*> sets;
  for (int k = kKernelSetReference + 1; k < kernel_set_count(); ++k) sets.push_back(kernel_set(k));
  return sets;
}

bool run_group(int group, const std::vector<const KernelSet*>& sets, uint64_t seed_offset,
               long* cases, std::string* failure) {
  Checker c(sets, kGroups[group].seed + seed_offset);
  kGroups[group].run(c);
  *cases += c.cases;
  *failure = c.failure;
  return !c.failed();
}

void report_faults() {
  std::signal(SIGSEGV, on_fault);
  std::signal(SIGBUS, on_fault);
}

}  // namespace dodont::equivalence
