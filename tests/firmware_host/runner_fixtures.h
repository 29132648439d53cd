// What the runner tests share: the source tree, the robot profiles, a model file's bytes loaded
// in place.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "profile/profile.h"

namespace dodont::runner::fixtures {

// $DODONT_SOURCE_DIR (ctest sets it), "." without.
inline std::string source_dir() {
  const char* s = std::getenv("DODONT_SOURCE_DIR");
  return s ? s : ".";
}

// models/profiles/NAME.
inline profile::RobotProfile load(const char* name) {
  profile::RobotProfile p;
  std::string error;
  EXPECT_TRUE(profile::load_profile(source_dir() + "/models/profiles/" + name, &p, &error))
      << error;
  return p;
}

// A model file's bytes in 8-byte aligned storage, loaded (the storage outlives the model).
struct Loaded {
  std::vector<uint64_t> storage;
  Model model{};
};
inline void load_bytes(const std::vector<uint8_t>& bytes, Loaded* l) {
  l->storage.assign(bytes.size() / 8 + 1, 0);
  std::memcpy(l->storage.data(), bytes.data(), bytes.size());
  Error err{};
  ASSERT_EQ(model_load(reinterpret_cast<const uint8_t*>(l->storage.data()), bytes.size(), &l->model,
                       &err),
            Status::kOk)
      << err.message;
}

}  // namespace dodont::runner::fixtures
