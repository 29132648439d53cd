// Test rig: a SimBus on in-process buses (one per profile bus) with a host port on each, driven by
// one test clock, optionally with a Bridge on the host ports.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "can/inproc_bus.h"
#include "profile/profile.h"
#include "protocol/body_state/codec.h"
#include "simbus.h"

namespace dodont::simbus::test {

inline std::string source_path(const std::string& rel) {
  const char* dir = std::getenv("DODONT_SOURCE_DIR");
  return std::string(dir != nullptr ? dir : ".") + "/" + rel;
}

inline std::vector<uint8_t> read_bytes(const std::string& path) {
  std::vector<uint8_t> out;
  FILE* f = std::fopen(path.c_str(), "rb");
  EXPECT_NE(f, nullptr) << path;
  if (f == nullptr) return out;
  uint8_t buf[65536];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.insert(out.end(), buf, buf + n);
  std::fclose(f);
  return out;
}

inline void write_bytes(const std::vector<uint8_t>& bytes, const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  EXPECT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
  std::fclose(f);
}

inline profile::RobotProfile load(const std::string& name) {
  profile::RobotProfile p;
  std::string error;
  EXPECT_TRUE(profile::load_profile(source_path("models/profiles/" + name + ".json"), &p, &error))
      << error;
  return p;
}

struct Rig {
  profile::RobotProfile profile;
  std::vector<std::unique_ptr<can::InprocBus>> buses;
  std::vector<can::CanTransport*> host;  // the host's end of each bus
  std::vector<can::CanTransport*> motors;
  SimBus sim;
  int64_t now = 1000000000;  // bus time starts at 1 s (0 reads as "no timestamp")

  // Returns the configure error ("" on success).
  std::string setup(const std::string& robot, const std::string& profile_name, SimOptions opt = {},
                    std::vector<Fault> faults = {}) {
    profile = load(profile_name);
    for (int b = 0; b < profile.bus_count; ++b) {
      buses.push_back(std::make_unique<can::InprocBus>("inproc" + std::to_string(b)));
      host.push_back(buses.back()->add_port("host", 1024));
      motors.push_back(buses.back()->add_port("simbus", 1024));
    }
    std::string error;
    if (!sim.configure(robot, profile, motors, opt, std::move(faults), &error)) return error;
    set_time(now);
    sim.start(now);
    return "";
  }
  void set_time(int64_t t) {
    now = t;
    for (auto& b : buses) b->set_time_ns(t);
  }
  // Host sends one frame to motor i.
  void send(int i, const uint8_t* data, uint8_t len) {
    can::CanFrame f;
    f.id = profile.motors[i].can_id;
    f.len = len;
    for (int k = 0; k < len; ++k) f.data[k] = data[k];
    host[profile.motors[i].bus]->send(f);
  }
  // Pops every frame waiting at the host end of bus b; the body-state node's frames (when the
  // profile has a node on b) are kept aside for node_frames().
  std::vector<can::CanFrame> replies(int b) {
    std::vector<can::CanFrame> out;
    can::CanFrame f;
    can::ErrorFrameInfo info;
    while (host[b]->receive(&f, &info, 0) != can::ReceiveResult::kEmpty) {
      const bool node = profile.body.present && b == profile.body.bus &&
                        body_state::frame_index(profile.body.layout, f) >= 0;
      (node ? node_buffer : out).push_back(f);
    }
    return out;
  }
  // The body-state node's frames received so far (in order), then forgotten.
  std::vector<can::CanFrame> node_frames() {
    if (profile.body.present) replies(profile.body.bus);
    std::vector<can::CanFrame> out;
    out.swap(node_buffer);
    return out;
  }
  std::vector<can::CanFrame> node_buffer;
};

}  // namespace dodont::simbus::test
