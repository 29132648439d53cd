// Robot profiles: the shipped examples load and match their MJCF joints; each validation rule
// rejects a broken profile with a message saying what is wrong.
#include "profile/profile.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>

namespace dodont::profile {
namespace {

std::string source_dir() {
  const char* d = std::getenv("DODONT_SOURCE_DIR");
  return d != nullptr ? d : ".";
}

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Joint names and ranges (degrees) declared in an MJCF file.
std::map<std::string, std::pair<double, double>> mjcf_joints(const std::string& path) {
  std::map<std::string, std::pair<double, double>> out;
  const std::string xml = read(path);
  const std::regex re(R"re(<joint name="([^"]+)"[^>]*range="([-0-9.]+) ([-0-9.]+)")re");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), re); it != std::sregex_iterator();
       ++it) {
    out[(*it)[1]] = {std::stod((*it)[2]), std::stod((*it)[3])};
  }
  return out;
}

TEST(Profile, ExamplesLoadAndMatchTheirMjcf) {
  for (const auto& [name, motors, buses] :
       {std::tuple{"cheetah", 6, 2}, std::tuple{"quadruped", 12, 4}}) {
    RobotProfile p;
    std::string error;
    const std::string path = source_dir() + "/models/profiles/" + name + ".json";
    ASSERT_TRUE(load_profile(path, &p, &error)) << error;
    EXPECT_EQ(p.name, name);
    EXPECT_EQ(p.motor_count, motors);
    EXPECT_EQ(p.bus_count, buses);
    EXPECT_EQ(p.timing.period_ns, 2000000);
    const auto joints = mjcf_joints(source_dir() + "/models/mjcf/" + p.model);
    ASSERT_FALSE(joints.empty()) << p.model;
    for (int i = 0; i < p.motor_count; ++i) {
      const MotorProfile& m = p.motors[i];
      const auto j = joints.find(m.joint);
      ASSERT_NE(j, joints.end()) << m.joint << " not in " << p.model;
      // Profile limits are the MJCF range in radians (5 decimals).
      EXPECT_NEAR(m.position_min_rad, j->second.first * M_PI / 180.0, 1e-4) << m.joint;
      EXPECT_NEAR(m.position_max_rad, j->second.second * M_PI / 180.0, 1e-4) << m.joint;
    }
  }
}

// A valid base profile as JSON; each test breaks one thing.
nlohmann::json base() {
  return nlohmann::json::parse(R"({
    "name": "t", "buses": 1, "period_us": 2000,
    "motor_types": {"m": {"p_max": 12.5, "v_max": 65, "kp_max": 500, "kd_max": 5, "t_max": 18}},
    "motors": [
      {"joint": "hip", "can_id": 1, "bus": 0, "ranges": "m", "position_limits_rad": [-1, 1],
       "torque_limit_nm": 10, "default_kp": 20, "default_kd": 0.5, "damping_kd": 1},
      {"joint": "knee", "can_id": 2, "bus": 0, "ranges": "m", "position_limits_rad": [-2, 0.5],
       "torque_limit_nm": 10, "default_kp": 20, "default_kd": 0.5, "damping_kd": 1}
    ]})");
}

std::string error_of(const nlohmann::json& j) {
  RobotProfile p;
  std::string error;
  EXPECT_FALSE(parse_profile(j.dump(), "t.json", &p, &error));
  return error;
}

TEST(Profile, BaseIsValid) {
  RobotProfile p;
  std::string error;
  ASSERT_TRUE(parse_profile(base().dump(), "t.json", &p, &error)) << error;
  EXPECT_EQ(p.find_joint("knee"), 1);
  EXPECT_EQ(p.find_joint("elbow"), -1);
  EXPECT_EQ(p.timing.setpoint_timeout_ns, 6000000);  // default
}

TEST(Profile, ValidationMessagesSayWhatIsWrong) {
  const auto expect = [](nlohmann::json j, const std::string& what) {
    const std::string e = error_of(j);
    EXPECT_NE(e.find(what), std::string::npos) << "got: " << e;
    EXPECT_EQ(e.rfind("t.json: ", 0), 0u) << e;
  };
  auto j = base();
  j["motors"][1]["can_id"] = 1;
  expect(j, "motors[1] 'knee': can_id 1 on bus 0 already used by motors[0] 'hip'");
  j = base();
  j["motors"][1]["joint"] = "hip";
  expect(j, "joint name used twice");
  j = base();
  j["motors"][0]["can_id"] = 200;
  expect(j, "can_id 200 outside 1..127");
  j = base();
  j["motors"][0]["can_id"] = 0;
  expect(j, "can_id 0 outside 1..127");
  j = base();
  j["motors"][0]["position_limits_rad"] = {-1, 13};
  expect(j, "leave the protocol range +-12.5");
  j = base();
  j["motors"][0]["offset_rad"] = 12.0;
  expect(j, "with offset 12 leave the protocol range");
  j = base();
  j["motors"][0]["position_limits_rad"] = {1, -1};
  expect(j, "min 1 is not below max -1");
  j = base();
  j["motors"][0]["torque_limit_nm"] = 20;
  expect(j, "torque_limit_nm 20 outside (0, t_max 18]");
  j = base();
  j["motors"][0]["default_kp"] = 600;
  expect(j, "default_kp 600 outside [0, kp_max 500]");
  j = base();
  j["motors"][0]["damping_kd"] = 0;
  expect(j, "damping_kd 0 outside (0, kd_max 5]");
  j = base();
  j["enable_tolerance_rad"] = -0.01;
  expect(j, "enable_tolerance_rad -0.01 outside [0, 0.2]");
  j = base();
  j["enable_tolerance_rad"] = 0.5;
  expect(j, "enable_tolerance_rad 0.5 outside [0, 0.2]");
  j = base();
  j["enable_tolerance_rad"] = "small";
  expect(j, "enable_tolerance_rad");
  j = base();
  j["enable_tolerance_rad"] = 0.1;
  j["motors"][0]["position_limits_rad"] = {-1, 12.45};
  expect(j, "widened by enable_tolerance_rad 0.1 leave the protocol range +-12.5");
  j = base();
  j["motors"][0]["bus"] = 1;
  expect(j, "bus 1 but the profile has 1 bus(es)");
  j = base();
  j["motors"][0]["direction"] = 2;
  expect(j, "direction must be 1 or -1");
  j = base();
  j["motors"][0]["ranges"] = "nope";
  expect(j, "ranges 'nope' not in motor_types");
  j = base();
  j["motor_types"]["m"]["kd_max"] = -5;
  expect(j, "must be > 0");
  j = base();
  j["motors"][0]["torque_limt_nm"] = 1;
  expect(j, "unknown key 'torque_limt_nm'");
  j = base();
  j["motors"][0].erase("damping_kd");
  expect(j, "missing 'damping_kd'");
  j = base();
  j["motors"][0]["default_kd"] = "0.5";
  expect(j, "'default_kd' must be a number");
  j = base();
  j["watchdog"] = {{"setpoint_timeout_us", 500}};
  expect(j, "setpoint_timeout_us is shorter than one period");
  j = base();
  j["watchdog"] = {{"reply_timeout_us", 0}};
  expect(j, "'reply_timeout_us' must be 1 .. 3600000000 us");
  j = base();
  j["period_us"] = 1000;
  for (int k = 2; k < 4; ++k) {
    auto m = j["motors"][0];
    m["joint"] = std::string(1, static_cast<char>('a' + k));
    m["can_id"] = k + 1;
    j["motors"].push_back(m);
  }
  expect(j, "bus 0: 4 motors need 1080 us per cycle, over 80% of period 1000 us");
  j = base();
  j["host_id"] = 2;
  expect(j, "can_id equals host_id 2");
  EXPECT_NE(error_of(nlohmann::json::array()).find("top level must be an object"),
            std::string::npos);
  RobotProfile p;
  std::string e;
  EXPECT_FALSE(parse_profile("{\"name\": ", "t.json", &p, &e));
  EXPECT_NE(e.find("t.json: "), std::string::npos);
  EXPECT_NE(e.find("parse error"), std::string::npos) << e;
  EXPECT_FALSE(load_profile("/nonexistent/profile.json", &p, &e));
  EXPECT_EQ(e, "/nonexistent/profile.json: cannot open profile");
}

}  // namespace
}  // namespace dodont::profile
