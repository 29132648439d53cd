// Parsing of trainer settings.
#include "checkpoint/config_values.h"

#include <cmath>
#include <stdexcept>

namespace dodont::checkpoint {
namespace {
[[noreturn]] void fail(const std::string& msg) {
  throw std::runtime_error(msg);
}
}  // namespace

int64_t parse_int(const std::string& key, const std::string& v) {
  size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != v.size()) fail(key + ": '" + v + "' is not an integer");
  return x;
}

double parse_double(const std::string& key, const std::string& v) {
  size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(x))
    fail(key + ": '" + v + "' is not a number");
  return x;
}

int positive_int(const std::string& key, const std::string& v) {
  const int64_t x = parse_int(key, v);
  if (x < 1 || x > (1 << 30)) fail(key + ": " + v + " is out of range [1, 2^30]");
  return static_cast<int>(x);
}

}  // namespace dodont::checkpoint
