// The runner.* key table (dodont/runner_keys.h): documented row for row in models/FORMAT.md
// §10.1, and enforced on files by metadata::check_runner_keys (unknown keys, wrong types).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "dodont/metadata.h"
#include "dodont/model_writer.h"
#include "dodont/runner_keys.h"

namespace dodont {
namespace {

using runner_keys::Key;
using runner_keys::Type;

std::string number(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<int64_t>(v));
  std::ostringstream s;
  s << v;
  return s.str();
}

// The FORMAT.md row of a key: | `name` | type and range | default | meaning |
std::string doc_row(const Key& k) {
  static const char* kTypeWords[] = {"integer", "number", "string", "string array", "number array"};
  std::string type = kTypeWords[static_cast<int>(k.type)];
  if (k.lo != 0 || k.hi != 0) {
    if (k.type == Type::kInt) type += ", " + number(k.lo) + " to " + number(k.hi);
    if (k.type == Type::kReal) type += " in (" + number(k.lo) + ", " + number(k.hi) + "]";
    if (k.type == Type::kStrings || k.type == Type::kNumbers) {
      type += ", " + number(k.lo) + " to " + number(k.hi) + " entries";
    }
  }
  return std::string("| `") + k.name + "` | " + type + " | " + k.default_value + " | " + k.meaning +
         " |";
}

TEST(RunnerKeys, NamesAreUniqueAndPrefixed) {
  std::set<std::string> seen;
  for (const Key& k : runner_keys::kAll) {
    EXPECT_EQ(std::string(k.name).rfind(runner_keys::kPrefix, 0), 0u) << k.name;
    EXPECT_TRUE(seen.insert(k.name).second) << k.name << " twice";
    EXPECT_EQ(runner_keys::find(k.name), &k);
    EXPECT_LE(k.lo, k.hi) << k.name;
  }
  EXPECT_EQ(runner_keys::find("runner.safety_treshold"), nullptr);
}

TEST(RunnerKeys, RangesAreInclusiveForIntegersAndOpenBelowForReals) {
  EXPECT_TRUE(runner_keys::kSafetyWindow.in_range(int64_t{1}));
  EXPECT_TRUE(runner_keys::kSafetyWindow.in_range(int64_t{256}));
  EXPECT_FALSE(runner_keys::kSafetyWindow.in_range(int64_t{0}));
  EXPECT_FALSE(runner_keys::kSafetyWindow.in_range(int64_t{257}));
  EXPECT_FALSE(runner_keys::kPeriodNs.in_range(INT64_MAX));
  EXPECT_FALSE(runner_keys::kFrameMaxAgeMs.in_range(0.0));
  EXPECT_TRUE(runner_keys::kFrameMaxAgeMs.in_range(1000.0));
  EXPECT_FALSE(runner_keys::kFrameMaxAgeMs.in_range(std::nan("")));
}

// FORMAT.md's table is the table: same keys, same order, same words. On a mismatch the test
// prints the rows to paste.
TEST(RunnerKeys, FormatMdDocumentsEveryKey) {
  const char* src = std::getenv("DODONT_SOURCE_DIR");
  ASSERT_NE(src, nullptr) << "set DODONT_SOURCE_DIR to the repository";
  std::ifstream f(std::string(src) + "/models/FORMAT.md");
  ASSERT_TRUE(f) << "cannot read models/FORMAT.md";
  std::vector<std::string> rows;
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("| `runner.", 0) == 0) rows.push_back(line);
  }
  std::string want;
  for (const Key& k : runner_keys::kAll) want += doc_row(k) + "\n";
  std::string have;
  for (const std::string& r : rows) have += r + "\n";
  EXPECT_EQ(have, want) << "models/FORMAT.md §10.1 should hold exactly these rows:\n" << want;
}

Model load(ModelWriter& w, std::vector<uint64_t>* storage) {
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_TRUE(w.finish(&bytes, &error)) << error;
  storage->assign((bytes.size() + 7) / 8, 0);
  std::memcpy(storage->data(), bytes.data(), bytes.size());
  Model m{};
  Error err;
  EXPECT_EQ(model_load(reinterpret_cast<const uint8_t*>(storage->data()), bytes.size(), &m, &err),
            Status::kOk)
      << err.message;
  return m;
}

// One value of every key, of its type, as the trainer and the exporter write them.
void write_every_key(ModelWriter& w) {
  for (const Key& k : runner_keys::kAll) {
    switch (k.type) {
      case Type::kInt:
        w.set_u32(k.name, 10);
        break;
      case Type::kReal:
        w.set_f32(k.name, 0.5f);
        break;
      case Type::kString:
        w.set_string(k.name, "damp");
        break;
      case Type::kStrings:
        w.set_array_string(k.name, {"q:a", "qd:a"});
        break;
      case Type::kNumbers:
        w.set_array_f32(k.name, {0.0f, 1.0f});
        break;
    }
  }
}

TEST(RunnerKeys, CheckAcceptsEveryKeyOfItsType) {
  ModelWriter w;
  w.set_string("dodont.kind", "deployable");
  w.set_string("instruction.camera", "{}");  // other prefixes are not the table's business
  write_every_key(w);
  std::vector<uint64_t> storage;
  const Model m = load(w, &storage);
  std::string error = "untouched";
  EXPECT_TRUE(metadata::check_runner_keys(m, &error));
  EXPECT_EQ(error, "untouched");
}

struct BadCase {
  const char* what;
  void (*edit)(ModelWriter&);
  const char* message;
};

TEST(RunnerKeys, CheckRefusesUnknownKeysAndWrongTypes) {
  const BadCase cases[] = {
      {"a typo'd key", [](ModelWriter& w) { w.set_f32("runner.safety_treshold", 0.9f); },
       "metadata runner.safety_treshold: not a runner key (models/FORMAT.md §10.1 lists them)"},
      {"a string where an integer belongs",
       [](ModelWriter& w) { w.set_string("runner.safety_window", "10"); },
       "metadata runner.safety_window: expected an integer"},
      {"two strings where one belongs",
       [](ModelWriter& w) {
         w.set_array_string("runner.action_mode", {"torque", "servo"});
       },
       "metadata runner.action_mode: expected one string"},
      {"numbers where strings belong",
       [](ModelWriter& w) { w.set_array_f32("runner.observation", {1.0f}); },
       "metadata runner.observation: expected a string or an array of strings"},
      {"a scalar where an array belongs", [](ModelWriter& w) { w.set_f32("runner.skills", 1.0f); },
       "metadata runner.skills: expected an array of f32, i32 or u32"},
  };
  for (const BadCase& c : cases) {
    ModelWriter w;
    w.set_string("dodont.kind", "deployable");
    c.edit(w);
    std::vector<uint64_t> storage;
    const Model m = load(w, &storage);
    std::string error;
    EXPECT_FALSE(metadata::check_runner_keys(m, &error)) << c.what;
    EXPECT_EQ(error, c.message) << c.what;
  }
}

}  // namespace
}  // namespace dodont
