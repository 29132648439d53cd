// Typed metadata reads over the loader's MetaView (entries already validated by model_load).
#include "dodont/metadata.h"

#include <bit>

namespace dodont::metadata {
namespace {

using format::MetaType;

uint32_t load_u32(const uint8_t* p) {
  return uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
}
uint64_t load_u64(const uint8_t* p) {
  return uint64_t{load_u32(p)} | uint64_t{load_u32(p + 4)} << 32;
}

bool find(const Model& m, const std::string& key, MetaView* out) {
  const uint32_t i = model_find_meta(m, key.c_str());
  if (i == format::kNone) return false;
  *out = model_meta(m, i);
  return true;
}

bool wrong(const std::string& key, const char* expected, std::string* error) {
  *error = "metadata " + key + ": expected " + expected;
  return false;
}

bool as_int(const MetaView& v, int64_t* out) {
  switch (static_cast<MetaType>(v.type)) {
    case MetaType::kU32:
      *out = load_u32(v.value);
      return true;
    case MetaType::kI32:
      *out = static_cast<int32_t>(load_u32(v.value));
      return true;
    case MetaType::kU64:
    case MetaType::kI64:
      *out = static_cast<int64_t>(load_u64(v.value));
      return true;
    default:
      return false;
  }
}

}  // namespace

bool read_int(const Model& m, const std::string& key, int64_t* out, std::string* error) {
  MetaView v;
  if (!find(m, key, &v)) return false;
  return as_int(v, out) || wrong(key, "an integer", error);
}

bool read_real(const Model& m, const std::string& key, double* out, std::string* error) {
  MetaView v;
  if (!find(m, key, &v)) return false;
  if (v.type == static_cast<uint32_t>(MetaType::kF32)) {
    *out = std::bit_cast<float>(load_u32(v.value));
    return true;
  }
  if (v.type == static_cast<uint32_t>(MetaType::kF64)) {
    *out = std::bit_cast<double>(load_u64(v.value));
    return true;
  }
  int64_t i = 0;
  if (!as_int(v, &i)) return wrong(key, "a number", error);
  *out = static_cast<double>(i);
  return true;
}

bool read_numbers(const Model& m, const std::string& key, std::vector<double>* out,
                  std::string* error) {
  MetaView v;
  if (!find(m, key, &v)) return false;
  const auto t = static_cast<MetaType>(v.array_type);
  if (v.type != static_cast<uint32_t>(MetaType::kArray) ||
      (t != MetaType::kF32 && t != MetaType::kI32 && t != MetaType::kU32)) {
    return wrong(key, "an array of f32, i32 or u32", error);
  }
  out->clear();
  for (uint32_t k = 0; k < v.count; ++k) {
    const uint32_t u = load_u32(v.value + 4 * uint64_t{k});
    out->push_back(t == MetaType::kF32   ? std::bit_cast<float>(u)
                   : t == MetaType::kI32 ? static_cast<double>(static_cast<int32_t>(u))
                                         : static_cast<double>(u));
  }
  return true;
}

bool read_strings(const Model& m, const std::string& key, std::vector<std::string>* out,
                  std::string* error) {
  MetaView v;
  if (!find(m, key, &v)) return false;
  out->clear();
  if (v.type == static_cast<uint32_t>(MetaType::kString)) {
    out->emplace_back(reinterpret_cast<const char*>(v.value), v.count);
    return true;
  }
  if (v.type != static_cast<uint32_t>(MetaType::kArray) ||
      v.array_type != static_cast<uint32_t>(MetaType::kString)) {
    return wrong(key, "a string or an array of strings", error);
  }
  const uint8_t* p = v.value;  // the loader checked every length against the entry's size
  for (uint32_t k = 0; k < v.count; ++k) {
    const uint32_t n = load_u32(p);
    out->emplace_back(reinterpret_cast<const char*>(p + 4), n);
    p += 4 + uint64_t{n};
  }
  return true;
}

bool check_runner_keys(const Model& m, std::string* error) {
  using runner_keys::Type;
  for (uint32_t i = 0; i < m.metadata_count; ++i) {
    const MetaView v = model_meta(m, i);
    const std::string key(reinterpret_cast<const char*>(v.key), v.key_bytes);
    if (key.compare(0, runner_keys::kPrefix.size(), runner_keys::kPrefix) != 0) continue;
    const runner_keys::Key* row = runner_keys::find(key);
    if (row == nullptr) {
      *error = "metadata " + key + ": not a runner key (models/FORMAT.md §10.1 lists them)";
      return false;
    }
    int64_t i64 = 0;
    double real = 0;
    std::vector<double> numbers;
    std::vector<std::string> strings;
    std::string e;  // the caller's *error stays untouched on success
    switch (row->type) {
      case Type::kInt:
        read_int(m, key, &i64, &e);
        break;
      case Type::kReal:
        read_real(m, key, &real, &e);
        break;
      case Type::kNumbers:
        read_numbers(m, key, &numbers, &e);
        break;
      case Type::kStrings:
        read_strings(m, key, &strings, &e);
        break;
      case Type::kString:
        if (read_strings(m, key, &strings, &e) && strings.size() != 1) {
          wrong(key, "one string", &e);
        }
        break;
    }
    if (!e.empty()) {
      *error = e;
      return false;
    }
  }
  return true;
}

}  // namespace dodont::metadata
