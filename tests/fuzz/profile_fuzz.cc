// libFuzzer target: any text through the robot-profile reader (nlohmann::json, then the profile's
// own checks): one line of error or a profile that validates, never a crash, a hang or an
// undefined cast (integers past 32 bits, ranges past float32 once slipped through).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "profile/profile.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dodont::profile::RobotProfile p;
  std::string error;
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (dodont::profile::parse_profile(text, "fuzz.json", &p, &error)) {
    if (!dodont::profile::validate_profile(p).empty()) std::abort();  // parsed means valid
  } else if (error.empty() || error.find('\n') != std::string::npos) {
    std::abort();  // a refusal is one line
  }
  return 0;
}
