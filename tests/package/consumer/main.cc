// Loads a model through the installed runtime and runs its self-tests.
#include <cstdio>
#include <vector>

#include "dodont/runtime.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  FILE* f = std::fopen(argv[1], "rb");
  if (!f) return 2;
  std::vector<unsigned long long> words(1 << 16);
  const size_t n = std::fread(words.data(), 1, words.size() * 8, f);
  std::fclose(f);
  dodont::Model m;
  dodont::Error err;
  if (dodont::model_load(reinterpret_cast<const uint8_t*>(words.data()), n, &m, &err) !=
      dodont::Status::kOk) {
    std::printf("load failed: %s\n", err.message);
    return 1;
  }
  alignas(64) static uint8_t arena[1 << 16];
  dodont::State s;
  if (dodont::state_init(m, arena, sizeof arena, dodont::KernelChoice::kAuto, &s, &err) !=
          dodont::Status::kOk ||
      dodont::model_selftest(m, s, &err) != dodont::Status::kOk) {
    std::printf("self-test failed: %s\n", err.message);
    return 1;
  }
  std::printf("consumer: self-test: pass (%u graphs)\n", m.graph_count);
  return 0;
}
