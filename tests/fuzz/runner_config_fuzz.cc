// libFuzzer target: any model file that loads (checksum off, so mutations reach every field),
// configured by the onboard runner on the cheetah's profile in each skill mode and, when it
// configures, stepped on moving feedback: the runner.* metadata and the quantisation records
// are the robot host's attack surface (a NaN goal index once wrote outside its buffer), so
// nothing may crash, overflow or read out of bounds, and every command stays inside the
// limiter's codes. A model with an 'instruction' graph is also configured with a camera and
// stepped on new, missing and stale frames (the pixel safety path).
#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bridge/bridge.h"
#include "dodont/runtime.h"
#include "profile/profile.h"
#include "runner/runner.h"

namespace {

const dodont::profile::RobotProfile& cheetah() {
  static const dodont::profile::RobotProfile p = [] {
    dodont::profile::RobotProfile out;
    std::string error;
    if (!dodont::profile::load_profile(DODONT_FUZZ_PROFILE, &out, &error)) std::abort();
    return out;
  }();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dodont;
  std::vector<uint64_t> words(size / 8 + 1);
  if (size) std::memcpy(words.data(), data, size);
  Model m;
  Error err;
  LoadOptions options;
  options.verify_checksum = false;
  if (model_load(reinterpret_cast<const uint8_t*>(words.data()), size, &m, &err, options) !=
      Status::kOk) {
    return 0;
  }
  const profile::RobotProfile& prof = cheetah();
  static std::vector<uint8_t> rgb(512 * 512 * 3);  // the largest frame a runner accepts
  for (int pass = 0; pass < 4; ++pass) {
    const int mode = pass % 3;
    runner::RunnerOptions o;
    o.camera = pass == 3;
    o.mode = static_cast<runner::SkillMode>(mode);
    if (o.mode == runner::SkillMode::kGoal) o.goal = {0.5, -0.5};
    runner::Runner r;
    std::string error;
    if (!r.configure(m, prof, o, &error)) continue;
    std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
    std::array<int16_t, body_state::kMaxFields> body{};
    std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
    for (int step = 0; step < 8; ++step) {
      for (int i = 0; i < prof.motor_count; ++i) {
        fb[static_cast<size_t>(i)].p = static_cast<uint16_t>(1 + (step * 9973 + i * 4099) % 65534);
        fb[static_cast<size_t>(i)].v = static_cast<uint16_t>((step * 131 + i * 7) % 4096);
        fb[static_cast<size_t>(i)].t = static_cast<uint16_t>((step * 71 + i * 13) % 4096);
      }
      for (size_t k = 0; k < body.size(); ++k)
        body[k] = static_cast<int16_t>((step * 1237 + static_cast<int>(k) * 311) % 65536 - 32768);
      for (size_t k = 0; k < rgb.size(); k += 97) rgb[k] = static_cast<uint8_t>(step * 31 + k);
      // a new frame, none new, then a stale one, in turn
      const runner::FrameInput frame{step % 3 == 1 ? nullptr : rgb.data(),
                                     step % 3 == 2 ? INT64_MAX : 1000000};
      r.step(fb.data(), body.data(), o.camera ? &frame : nullptr, cmd.data());
      if (r.has_servo()) r.servo_tick(fb.data(), cmd.data());
      for (int i = 0; i < prof.motor_count; ++i) {
        const bridge::RawLimits l = bridge::raw_limits(prof.motors[static_cast<size_t>(i)]);
        const mit::CommandRaw& c = cmd[static_cast<size_t>(i)];
        if (c.t < l.t_lo || c.t > l.t_hi || c.kp > l.kp_hi || c.kd > l.kd_hi) std::abort();
      }
    }
  }
  return 0;
}
