// dodont-make-golden OUTDIR: writes the golden models of tests/golden/ (deterministic: the same
// bytes every time, which golden_files_test checks against the committed files).
#include <cstdio>
#include <string>

#include "dodont/model_writer.h"
#include "support/model_builders.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: dodont-make-golden OUTDIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const struct {
    const char* name;
    std::vector<uint8_t> (*make)();
  } files[] = {{"policy_mlp.ddnt", dodont::testing::golden_policy_mlp},
               {"cnn_scorer.ddnt", dodont::testing::golden_cnn_scorer},
               {"every_op.ddnt", dodont::testing::golden_every_op},
               {"policy_mixed.ddnt", dodont::testing::golden_policy_mixed},
               {"policy_blocked.ddnt", dodont::testing::golden_policy_blocked}};
  for (const auto& f : files) {
    std::string error;
    if (!dodont::write_file_atomic(dir + "/" + f.name, f.make(), &error)) {
      std::fprintf(stderr, "dodont-make-golden: %s\n", error.c_str());
      return 1;
    }
  }
  return 0;
}
