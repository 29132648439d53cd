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
       {std::tuple{"cheetah", 6, 2}, std::tuple{"quadruped", 16, 5}}) {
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
  expect(j, "must be in (0, 1e5]");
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

// The example profiles' body nodes carry exactly the elements the trainer's observation names
// (trainer/envs/host_layout.cc) that no motor reports.
// Values a damaged profile can carry that were once read as something else: integers past 32 bits
// truncated by the cast (host_id 2^32 read as 0, stuck_replies 2^33 + 25 as 25), ranges no MIT
// code can resolve (t_max 1e35 encodes a zero torque as -t_max), and a key given twice (the last
// won).
TEST(Profile, HostileValuesAreRefusedNotReinterpreted) {
  const auto expect = [](const std::string& text, const std::string& what) {
    RobotProfile p;
    std::string e;
    EXPECT_FALSE(parse_profile(text, "t.json", &p, &e)) << what;
    EXPECT_NE(e.find(what), std::string::npos) << "got: " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  };
  auto j = base();
  j["host_id"] = uint64_t{1} << 32;
  expect(j.dump(), "'host_id' is outside the 32-bit integer range");
  j = base();
  j["encoder_checks"] = {{"stuck_replies", (int64_t{1} << 33) + 25}};
  expect(j.dump(), "'stuck_replies' is outside the 32-bit integer range");
  j = base();
  j["buses"] = 18446744073709551615ull;
  expect(j.dump(), "'buses' is outside the 32-bit integer range");
  j = base();
  j["motor_types"]["m"]["t_max"] = 1e35;
  expect(j.dump(), "must be in (0, 1e5]");
  j = base();  // found by profile_fuzz: a key with a newline in it made a two-line refusal
  j["motors"][0]["ra\nges"] = "m";
  expect(j.dump(), "unknown key 'ra\\x0Ages'");
  std::string twice = base().dump();
  twice.insert(1, R"("buses": 3, )");  // the dump's own "buses": 1 comes later
  expect(twice, "key 'buses' appears twice in one object");
}

TEST(Profile, ExampleBodyNodes) {
  RobotProfile p;
  std::string error;
  ASSERT_TRUE(load_profile(source_dir() + "/models/profiles/cheetah.json", &p, &error)) << error;
  ASSERT_TRUE(p.body.present);
  const std::vector<std::string> cheetah = {"q:rootx",  "q:rootz",  "q:rooty",
                                            "qd:rootx", "qd:rootz", "qd:rooty"};
  const std::vector<std::string> cheetah_units = {"m", "m", "rad", "m/s", "m/s", "rad/s"};
  ASSERT_EQ(p.body.field_count(), 6);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(p.body.fields[i].name, cheetah[i]);
    EXPECT_EQ(p.body.fields[i].unit, cheetah_units[i]);
  }
  EXPECT_EQ(p.body.layout.transport, body_state::Transport::kClassic);
  EXPECT_EQ(body_state::frame_count(p.body.layout), 2);
  EXPECT_EQ(p.body.find_field("qd:rooty"), 5);
  EXPECT_EQ(p.body.find_field("q:bthigh"), -1);
  EXPECT_LE(p.body.timeout_ns, p.timing.reply_timeout_ns);

  ASSERT_TRUE(load_profile(source_dir() + "/models/profiles/quadruped.json", &p, &error)) << error;
  ASSERT_TRUE(p.body.present);
  ASSERT_EQ(p.body.field_count(), 37);
  EXPECT_STREQ(p.body.fields[0].name, "xpos:torso:0");
  EXPECT_STREQ(p.body.fields[6].name, "upright:torso");
  EXPECT_STREQ(p.body.fields[6].unit, "1");
  EXPECT_STREQ(p.body.fields[12].name, "sensor:imu_gyro:2");
  EXPECT_STREQ(p.body.fields[12].unit, "rad/s");
  EXPECT_STREQ(p.body.fields[13].name, "asinh:sensor:force_toe_front_left:0");
  EXPECT_STREQ(p.body.fields[13].unit, "asinh(N)");
  EXPECT_STREQ(p.body.fields[36].name, "asinh:sensor:torque_toe_back_left:2");
  EXPECT_EQ(body_state::frame_count(p.body.layout), 13);
}

nlohmann::json with_body() {
  auto j = base();
  j["body_state"] = nlohmann::json::parse(R"({
    "bus": 0, "transport": "classic", "base_id": 256, "data_id": 4660, "rate_hz": 500,
    "timeout_us": 6000,
    "fields": [{"name": "q:rootx", "unit": "m", "range": 100},
               {"name": "sensor:imu_gyro", "components": 3, "unit": "rad/s", "range": 35}]})");
  return j;
}

TEST(Profile, BodyStateParses) {
  RobotProfile p;
  std::string error;
  ASSERT_TRUE(parse_profile(with_body().dump(), "t.json", &p, &error)) << error;
  EXPECT_TRUE(p.body.present);
  EXPECT_EQ(p.body.field_count(), 4);
  EXPECT_STREQ(p.body.fields[3].name, "sensor:imu_gyro:2");
  EXPECT_FLOAT_EQ(p.body.fields[3].range, 35.0f);
  EXPECT_EQ(p.body.layout.base_id, 256u);
  EXPECT_EQ(p.body.layout.data_id, 4660);
  EXPECT_EQ(p.body.max_delta_counter, 2);  // default
  EXPECT_EQ(p.body.sample_period_ns(), 2000000);
  EXPECT_EQ(p.body.timeout_ns, 6000000);
  ASSERT_TRUE(parse_profile(base().dump(), "t.json", &p, &error)) << error;
  EXPECT_FALSE(p.body.present);
}

TEST(Profile, BodyStateValidationMessages) {
  const auto expect = [](nlohmann::json j, const std::string& what) {
    const std::string e = error_of(j);
    EXPECT_NE(e.find(what), std::string::npos) << "got: " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  };
  auto j = with_body();
  j["body_state"]["bus"] = 1;
  expect(j, "body_state: bus 1 but the profile has 1 bus(es)");
  j = with_body();
  j["body_state"]["transport"] = "ethernet";
  expect(j, "'transport' must be \"classic\" or \"fd\"");
  j = with_body();
  j["body_state"]["base_id"] = 2;
  expect(j, "frame id 2 is motor 'knee''s can_id on bus 0");
  j = with_body();
  j["body_state"]["base_id"] = 0x7FF;
  expect(j, "leave the identifier range");
  j = with_body();
  j["body_state"]["base_id"] = 0;
  expect(j, "frame id 0 is the host_id");
  j = with_body();
  j["body_state"]["data_id"] = 70000;
  expect(j, "data_id 70000 outside 0..65535");
  j = with_body();
  j["body_state"]["timeout_us"] = 1000;
  expect(j, "timeout_us 1000 is shorter than one sample period (2000 us)");
  j = with_body();
  j["body_state"]["rate_hz"] = 5000;
  j["body_state"]["timeout_us"] = 3000;
  expect(j, "15 or more sample periods: the counter could wrap unseen");
  j = with_body();
  j["body_state"]["timeout_us"] = 8000;
  expect(j, "exceeds watchdog.reply_timeout_us 6000");
  j = with_body();
  j["body_state"]["fields"][0]["unit"] = "meters";
  expect(j, "fields[0] 'q:rootx': 'unit' must be one of");
  j = with_body();
  j["body_state"]["fields"][0]["range"] = 0;
  expect(j, "fields[0] 'q:rootx': range must be in (0, 1e6]");
  j = with_body();
  j["body_state"]["fields"][0]["name"] = "q:hip";
  expect(j, "element 'q:hip' is a motor's feedback");
  j = with_body();
  j["body_state"]["fields"][1]["name"] = "q:rootx";
  j["body_state"]["fields"][1].erase("components");
  expect(j, "element 'q:rootx' listed twice");
  j = with_body();
  j["body_state"]["fields"][0]["typo"] = 1;
  expect(j, "fields[0] 'q:rootx': unknown key 'typo'");
  j = with_body();
  j["body_state"]["transport"] = "fd";
  j["body_state"]["fields"][1]["components"] = 11;
  expect(j, "12 fields, a CAN FD frame (E2E P01 bound) carries 1..11");
  j = with_body();
  j["body_state"].erase("timeout_us");
  expect(j, "missing 'timeout_us'");
  j = with_body();
  j["body_state"]["max_delta_counter"] = 9;
  expect(j, "max_delta_counter 9 outside 1..7");
  // 2 motors (540 us) + 16 frames of 135 us at 500 Hz do not fit in 80% of 2000 us.
  j = with_body();
  j["body_state"]["fields"][1]["components"] = 47;
  expect(j, "body_state: bus 0 needs 2700 us per period for 2 motors and 16 body frame(s)");
  // A bus with only the body node on it is fine.
  j = with_body();
  j["buses"] = 2;
  j["body_state"]["bus"] = 1;
  RobotProfile p;
  std::string e;
  EXPECT_TRUE(parse_profile(j.dump(), "t.json", &p, &e)) << e;
}

}  // namespace
}  // namespace dodont::profile
