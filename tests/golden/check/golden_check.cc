// dodont-golden-check: runs every self-test vector of the given model files, op by op, on every
// kernel set this machine has, and prints one FNV-1a hash per layer (the output of each op over
// all vectors) and one over everything. It links the runtime alone (and its file reader), so
// tests/golden/bitexact.sh builds it for every target and compiler and compares the hashes with
// the committed ones.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "dodont/file_io.h"
#include "dodont/runtime.h"
#include "kernels/kernel_set.h"

namespace {

struct Fnv {
  uint64_t h = 0xcbf29ce484222325ull;
  void add(const void* p, size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  }
};

const char* base_name(const char* path) {
  const char* slash = std::strrchr(path, '/');
  return slash ? slash + 1 : path;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dodont;
  if (argc < 2) {
    std::fprintf(stderr, "usage: dodont-golden-check MODEL...\n");
    return 2;
  }
  Fnv all;
  int status = 0;
  for (int a = 1; a < argc; ++a) {
    FileStorage words;
    size_t size = 0;
    std::string read_error;
    const bool readable = read_file_aligned(argv[a], &words, &size, &read_error) && size > 0;
    Model m;
    Error err;
    if (!readable ||
        model_load(reinterpret_cast<uint8_t*>(words.data()), size, &m, &err) != Status::kOk) {
      std::fprintf(stderr, "dodont-golden-check: %s: %s\n", argv[a],
                   readable ? err.message : "cannot read the file");
      return 1;
    }
    std::vector<uint64_t> arena_words(static_cast<size_t>(m.arena_bytes / 8 + 16));
    uint8_t* arena = reinterpret_cast<uint8_t*>(
        (reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
    std::vector<uint64_t> reference;  // layer hashes of the reference set, in print order
    for (int k = 0; k < kernel_set_count(); ++k) {
      State s;
      state_init(m, arena, static_cast<size_t>(m.arena_bytes), KernelChoice::kReference, &s, &err);
      s.kernels = k;
      size_t line = 0;
      for (uint32_t si = 0; si < m.selftest_count; ++si) {
        const SelftestView st = model_selftest(m, si);
        const GraphView g = model_graph(m, st.graph);
        std::vector<Fnv> layer(g.op_count);
        for (uint32_t vec = 0; vec < st.vector_count; ++vec) {
          for (uint32_t i = 0; i < g.input_count; ++i) {
            const ValueView v = model_value(m, g.inputs[i]);
            const unsigned char* src =
                static_cast<const unsigned char*>(model_tensor(m, st.input_tensors[i]).data);
            std::memcpy(graph_input(m, s, st.graph, i), src + uint64_t{vec} * v.bytes,
                        static_cast<size_t>(v.bytes));
          }
          for (uint32_t o = 0; o < g.op_count; ++o) {
            graph_run_op(m, s, st.graph, o);
            const uint32_t out = model_op(m, g.first_op + o).output;
            layer[o].add(value_data(m, s, out), static_cast<size_t>(model_value(m, out).bytes));
          }
        }
        for (uint32_t o = 0; o < g.op_count; ++o, ++line) {
          const char* name = format::op_name(model_op(m, g.first_op + o).op);
          if (k == 0) {
            reference.push_back(layer[o].h);
            all.add(&layer[o].h, sizeof layer[o].h);
            std::printf("%s %s op%u %s %016llx\n", base_name(argv[a]), g.name, o, name,
                        static_cast<unsigned long long>(layer[o].h));
          } else if (layer[o].h != reference[line]) {
            std::printf("MISMATCH %s %s op%u %s: kernels '%s' give %016llx, reference %016llx\n",
                        base_name(argv[a]), g.name, o, name, kernel_set(k)->name,
                        static_cast<unsigned long long>(layer[o].h),
                        static_cast<unsigned long long>(reference[line]));
            status = 1;
          }
        }
      }
      if (model_selftest(m, s, &err) != Status::kOk) {
        std::printf("SELFTEST %s: %s\n", base_name(argv[a]), err.message);
        status = 1;
      }
    }
  }
  std::printf("all %016llx\n", static_cast<unsigned long long>(all.h));
  return status;
}
