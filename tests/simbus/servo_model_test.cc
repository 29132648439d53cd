// The quadruped's servos on the host (firmware_host/runner/servo_model.h) against MuJoCo's own
// actuators: from the trainer's host layout (runner.servo_* written from the MJCF) and the
// quadruped profile, the integer torques the runner sends each hinge must be the hinge torques
// MuJoCo's filtered position servos produce (qfrc_actuator) for the same joint angles and
// activations, to the MIT fields' quantisation; act must follow MuJoCo's filter; torques past the
// profile's limit are clamped and counted; the tick allocates nothing.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "checkpoint/checkpoint_io.h"
#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "envs/host_layout.h"
#include "envs/rng.h"
#include "envs/robot_model.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/servo_model.h"
#include "support/allocation_counter.h"

namespace dodont {
namespace {

std::string source(const std::string& rel) {
  const char* dir = std::getenv("DODONT_SOURCE_DIR");
  return std::string(dir != nullptr ? dir : ".") + "/" + rel;
}

struct Fixture {
  std::shared_ptr<const envs::RobotModel> rm = envs::load_robot(envs::Robot::kQuadruped);
  envs::HostLayout layout = envs::host_layout(*rm);
  profile::RobotProfile prof;
  std::vector<uint64_t> storage;
  Model model{};
  std::vector<double> scale, zp;  // the policy output quantisation handed to the servos
  runner::ServoModel servo;

  void build() {
    std::string error;
    ASSERT_TRUE(profile::load_profile(source("models/profiles/quadruped.json"), &prof, &error))
        << error;
    ModelWriter w;
    w.set_string("dodont.kind", "checkpoint");
    checkpoint::add_runner_metadata(w, layout, 4);
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(w.finish(&bytes, &error)) << error;
    storage.assign(bytes.size() / 8 + 1, 0);
    std::memcpy(storage.data(), bytes.data(), bytes.size());
    Error err{};
    ASSERT_EQ(
        model_load(reinterpret_cast<const uint8_t*>(storage.data()), bytes.size(), &model, &err),
        Status::kOk)
        << err.message;
    scale.assign(layout.action.size(), 1.0 / 16384);
    zp.assign(layout.action.size(), 0.0);
    ASSERT_TRUE(
        servo.configure(model, prof, layout.action, scale, zp, prof.timing.period_ns, &error))
        << error;
  }

  mit::ReplyRaw reply(int i, double q) const {
    const profile::MotorProfile& mp = prof.motors[static_cast<size_t>(i)];
    mit::ReplyRaw r{};
    r.motor_id = mp.can_id;
    r.p = static_cast<uint16_t>(
        mit::float_to_uint(static_cast<float>(mp.direction * (q - mp.offset_rad)), -mp.ranges.p_max,
                           mp.ranges.p_max, mit::kPositionBits));
    r.v = 1u << (mit::kVelocityBits - 1);
    r.t = 1u << (mit::kTorqueBits - 1);
    r.len = 8;
    return r;
  }
  double torque_nm(int i, uint16_t t) const {
    const profile::MotorProfile& mp = prof.motors[static_cast<size_t>(i)];
    return mp.direction *
           mit::uint_to_float(t, -mp.ranges.t_max, mp.ranges.t_max, mit::kTorqueBits);
  }
};

// Random joint angles inside the limits and a constant ctrl held for 7 bridge periods: the host's
// act is ctrl (1 - (1 - h / tau)^7) (MuJoCo's Euler filter at h), and its torques are MuJoCo's.
TEST(ServoModel, TorquesAndActivationsMatchMuJoCosActuators) {
  Fixture f;
  ASSERT_NO_FATAL_FAILURE(f.build());
  const mjModel* m = f.rm->mj();
  mjData* d = mj_makeData(m);
  envs::Rng rng(7);
  const int n = f.servo.count();
  ASSERT_EQ(n, m->nu);
  const double h = static_cast<double>(f.prof.timing.period_ns) * 1e-9;
  double worst = 0, largest = 0;
  for (int trial = 0; trial < 50; ++trial) {
    mj_resetData(m, d);
    std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
    for (int i = 0; i < f.prof.motor_count; ++i) {
      const profile::MotorProfile& mp = f.prof.motors[static_cast<size_t>(i)];
      const double u = 0.5 + 0.5 * std::tanh(rng.normal());
      const double q = mp.position_min_rad + u * (mp.position_max_rad - mp.position_min_rad);
      const int j = mj_name2id(m, mjOBJ_JOINT, mp.joint);
      ASSERT_GE(j, 0) << mp.joint;
      d->qpos[m->jnt_qposadr[j]] = q;
      fb[static_cast<size_t>(i)] = f.reply(i, q);
    }
    // the joint angle MuJoCo sees is the one the motor reports (16-bit position)
    for (int i = 0; i < f.prof.motor_count; ++i) {
      const profile::MotorProfile& mp = f.prof.motors[static_cast<size_t>(i)];
      const int j = mj_name2id(m, mjOBJ_JOINT, mp.joint);
      d->qpos[m->jnt_qposadr[j]] =
          mp.direction * mit::uint_to_float(fb[static_cast<size_t>(i)].p, -mp.ranges.p_max,
                                            mp.ranges.p_max, mit::kPositionBits) +
          mp.offset_rad;
    }
    std::array<int16_t, runner::kMaxServos> action{};
    f.servo.reset();
    for (int a = 0; a < n; ++a)
      action[static_cast<size_t>(a)] =
          static_cast<int16_t>(std::lround(16384 * std::tanh(rng.normal())));
    EXPECT_EQ(f.servo.set_ctrl(action.data()), 0);
    std::array<uint16_t, profile::kMaxMotors> t_code{};
    constexpr int kTicks = 7;
    for (int t = 0; t < kTicks; ++t) f.servo.tick(fb.data(), t_code.data());
    for (int a = 0; a < n; ++a) {
      const double lo = m->actuator_ctrlrange[2 * a], hi = m->actuator_ctrlrange[2 * a + 1];
      const double ctrl = lo + 0.5 * (action[static_cast<size_t>(a)] / 16384.0 + 1) * (hi - lo);
      const double tau = m->actuator_dynprm[mjNDYN * a];
      const double act = ctrl * (1 - std::pow(1 - h / tau, kTicks));
      EXPECT_NEAR(f.servo.act()[a] * std::ldexp(1.0, -runner::kActFracBits), act, 2e-5) << a;
      d->act[a] = act;
    }
    // MuJoCo's actuator forces for the act the host had before its last tick
    f.servo.tick(fb.data(), t_code.data());
    for (int a = 0; a < n; ++a) {
      const double lo = m->actuator_ctrlrange[2 * a], hi = m->actuator_ctrlrange[2 * a + 1];
      const double ctrl = lo + 0.5 * (action[static_cast<size_t>(a)] / 16384.0 + 1) * (hi - lo);
      const double tau = m->actuator_dynprm[mjNDYN * a];
      d->act[a] = ctrl * (1 - std::pow(1 - h / tau, kTicks));
    }
    mj_forward(m, d);
    for (int i = 0; i < f.prof.motor_count; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, f.prof.motors[static_cast<size_t>(i)].joint);
      const double want = d->qfrc_actuator[m->jnt_dofadr[j]];
      if (std::fabs(want) > f.prof.motors[static_cast<size_t>(i)].torque_limit_nm) continue;
      const double got = f.torque_nm(i, t_code[static_cast<size_t>(i)]);
      worst = std::max(worst, std::fabs(got - want));
      largest = std::max(largest, std::fabs(want));
    }
  }
  mj_deleteData(d);
  // one 12-bit torque step (0.49 N m at t_max 1000) plus rounding
  EXPECT_LE(worst, 0.55) << "largest torque compared " << largest;
  EXPECT_GT(largest, 50.0);  // the states exercise the servos, not only their rest
}

// A target the servo cannot reach within the profile's torque limit: every hinge torque stays
// inside it, each clamp is counted, and the tick allocates nothing.
TEST(ServoModel, TorquesAreClampedToTheProfileAndTheTickAllocatesNothing) {
  Fixture f;
  ASSERT_NO_FATAL_FAILURE(f.build());
  std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
  for (int i = 0; i < f.prof.motor_count; ++i)
    fb[static_cast<size_t>(i)] = f.reply(i, f.prof.motors[static_cast<size_t>(i)].position_min_rad);
  std::array<int16_t, runner::kMaxServos> action{};
  action.fill(32767);  // past +1: clamped to the ctrl range, and counted
  EXPECT_EQ(f.servo.set_ctrl(action.data()), f.servo.count());
  std::array<uint16_t, profile::kMaxMotors> t_code{};
  int clamped = 0;
#if defined(DODONT_COUNT_ALLOCATIONS)
  const long before = ::dodont::testing::heap_allocations();
#endif
  for (int t = 0; t < 500; ++t) clamped += f.servo.tick(fb.data(), t_code.data());
#if defined(DODONT_COUNT_ALLOCATIONS)
  EXPECT_EQ(::dodont::testing::heap_allocations() - before, 0);
#endif
  EXPECT_GT(clamped, 0);
  for (int i = 0; i < f.prof.motor_count; ++i) {
    // (the commands around these codes, kp = kd = 0: runner_test RunnerServo)
    EXPECT_LE(std::fabs(f.torque_nm(i, t_code[static_cast<size_t>(i)])),
              f.prof.motors[static_cast<size_t>(i)].torque_limit_nm + 0.5)
        << i;
  }
}

// Bad servo metadata is one line naming the key.
TEST(ServoModel, MetadataThatDoesNotFitIsOneLine) {
  Fixture f;
  ASSERT_NO_FATAL_FAILURE(f.build());
  std::string error;
  runner::ServoModel s;
  std::vector<std::string> fewer(f.layout.action.begin(), f.layout.action.end() - 1);
  EXPECT_FALSE(s.configure(f.model, f.prof, fewer, f.scale, f.zp, f.prof.timing.period_ns, &error));
  EXPECT_NE(error.find("runner.servo_transmission has 192 entries"), std::string::npos) << error;
  profile::RobotProfile twelve = f.prof;
  twelve.motor_count = 12;  // the ankles gone, as a 12-motor robot would have it
  EXPECT_FALSE(s.configure(f.model, twelve, f.layout.action, f.scale, f.zp, f.prof.timing.period_ns,
                           &error));
  EXPECT_NE(error.find("runner.servo_joints[12] 'yaw_back_left': not a motor"), std::string::npos)
      << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace dodont
