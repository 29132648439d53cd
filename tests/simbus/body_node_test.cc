// The emulated body-state node on the wire: what a host decoding models/BODY_STATE.md reads off
// the bus (ids, counters, CRCs, values against MuJoCo's state) and what each node fault does to
// the frames. The runner's reaction to the same faults is in body_node_runner_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "body_node.h"
#include "envs/host_layout.h"
#include "envs/observation.h"
#include "envs/robot_model.h"
#include "protocol/body_state/codec.h"
#include "rig.h"

namespace dodont::simbus {
namespace {

using test::Rig;

// One decoded sample: the counter of each frame and the fields.
struct Decoded {
  std::vector<int> counters;
  std::vector<body_state::FrameCheck> checks;
  body_state::Sample sample;
};

// Reads every node frame waiting on the node's bus (motor replies are dropped).
std::vector<Decoded> read_samples(Rig& r) {
  const profile::BodyStateNode& node = r.profile.body;
  const int per_sample = body_state::frame_count(node.layout);
  std::vector<Decoded> out;
  for (const can::CanFrame& f : r.node_frames()) {
    const int k = body_state::frame_index(node.layout, f);
    if (k == 0 || out.empty() || static_cast<int>(out.back().counters.size()) >= per_sample) {
      out.emplace_back();
    }
    int index = -1;
    uint8_t counter = 0;
    out.back().checks.push_back(
        body_state::unpack_frame(node.layout, f, &index, &counter, &out.back().sample));
    out.back().counters.push_back(counter);
  }
  return out;
}

// The cheetah moving: root velocity and joint speeds non-zero, so every field changes.
void moving_start(Rig& r) {
  const mjModel* m = r.sim.model();
  std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(static_cast<size_t>(m->nv), 0.0);
  qpos[1] = 0.1;  // rootz
  qvel[0] = 2.0;  // rootx: 2 m/s forward
  qvel[1] = 0.5;
  qvel[2] = -1.5;  // pitching
  std::string error;
  ASSERT_TRUE(r.sim.set_state(qpos, qvel, &error)) << error;
}

// Advances the real-time simbus (no commands: the robot falls and rolls) period by period,
// collecting the node's samples.
std::vector<Decoded> run_for(Rig& r, int periods) {
  std::vector<Decoded> all;
  for (int t = 0; t < periods; ++t) {
    r.sim.service(r.now);
    for (Decoded& d : read_samples(r)) all.push_back(d);
    r.set_time(r.now + r.profile.timing.period_ns);
  }
  return all;
}

std::string setup_node(Rig& r, bool ideal, std::vector<Fault> faults = {}) {
  SimOptions o;
  o.body_ideal = ideal;
  return r.setup("cheetah", "cheetah", o, std::move(faults));
}

Fault parse(const profile::RobotProfile& p, const std::string& line) {
  Fault f;
  bool is_fault = false;
  std::string error;
  EXPECT_TRUE(parse_fault_line(line, p, &f, &is_fault, &error)) << error;
  return f;
}

TEST(BodyNode, CleanNodeCarriesMujocosStateWithinTheFieldResolution) {
  Rig r;
  ASSERT_EQ(setup_node(r, true), "");
  ASSERT_TRUE(r.sim.body().present());
  moving_start(r);
  const profile::BodyStateNode& node = r.profile.body;
  const int periods = 100;
  int samples = 0;
  for (int t = 0; t < periods; ++t) {
    r.sim.service(r.now);
    const std::vector<Decoded> got = read_samples(r);
    ASSERT_EQ(got.size(), 1u) << "one sample per 2 ms period at 500 Hz";
    const Decoded& d = got[0];
    ASSERT_EQ(static_cast<int>(d.checks.size()), body_state::frame_count(node.layout));
    for (size_t k = 0; k < d.checks.size(); ++k) {
      EXPECT_EQ(d.checks[k], body_state::FrameCheck::kOk);
      EXPECT_EQ(d.counters[k], samples % body_state::kCounterModulo);
    }
    for (int k = 0; k < node.field_count(); ++k) {
      const profile::BodyField& f = node.fields[static_cast<size_t>(k)];
      const double got_v = body_state::to_real(d.sample.value[static_cast<size_t>(k)], f.range);
      const double want = r.sim.body().true_value(k);
      // Rounded to the nearest code: within half an LSB (plus float rounding).
      EXPECT_LE(std::fabs(got_v - want), 0.5 * f.range / body_state::kFullScale + 1e-9)
          << f.name << " at period " << t;
    }
    // The fields are MuJoCo's root joints, read directly.
    EXPECT_NEAR(r.sim.body().true_value(0), r.sim.data()->qpos[0], 1e-12);  // q:rootx
    ++samples;
    r.set_time(r.now + r.profile.timing.period_ns);
  }
  EXPECT_GT(r.sim.data()->qpos[0], 0.05) << "the robot moved forward, so rootx was exercised";
  EXPECT_EQ(r.sim.body().counters().samples, static_cast<uint64_t>(periods));
}

TEST(BodyNode, ProfileNoiseAndBiasAreApplied) {
  Rig r;
  ASSERT_EQ(setup_node(r, false), "");
  profile::BodyStateNode node = r.profile.body;
  node.sim_latency_ns = 0;
  node.fields[1].sim_bias = 0.05f;  // q:rootz 5 cm high
  BodyNode n;
  std::string error;
  ASSERT_TRUE(n.configure(r.sim.model(), node, false, 7, &error)) << error;
  mjData* d = r.sim.data();
  n.reset(d);
  n.start(0);
  const int samples = 2000;
  std::vector<double> sum(static_cast<size_t>(node.field_count())), sum2(sum.size());
  can::CanFrame fr[body_state::kMaxClassicFrames];
  for (int t = 0; t < samples; ++t) {
    d->time += 0.002;
    n.record(d);
    const int frames = n.poll(static_cast<int64_t>(t) * node.sample_period_ns(), {}, fr);
    ASSERT_EQ(frames, body_state::frame_count(node.layout));
    body_state::Sample smp;
    for (int k = 0; k < frames; ++k) {
      int index = 0;
      uint8_t counter = 0;
      ASSERT_EQ(body_state::unpack_frame(node.layout, fr[k], &index, &counter, &smp),
                body_state::FrameCheck::kOk);
    }
    for (int k = 0; k < node.field_count(); ++k) {
      const double e =
          body_state::to_real(smp.value[static_cast<size_t>(k)], node.fields[k].range) -
          n.true_value(k);
      sum[static_cast<size_t>(k)] += e;
      sum2[static_cast<size_t>(k)] += e * e;
    }
  }
  for (int k = 0; k < node.field_count(); ++k) {
    const profile::BodyField& f = node.fields[static_cast<size_t>(k)];
    const double mean = sum[static_cast<size_t>(k)] / samples;
    const double sd = std::sqrt(sum2[static_cast<size_t>(k)] / samples - mean * mean);
    const double lsb = f.range / body_state::kFullScale;
    // Noise std within 10 % (2000 samples: the estimate's own spread is ~1.6 %), plus the
    // rounding's lsb / sqrt(12) where the noise is well above one code; below that (q:rootx:
    // 2 mm of noise on a 6.1 mm code) rounding shapes it and only a bound holds. Mean at the
    // bias within 4 standard errors.
    const double want_sd = std::sqrt(double{f.sim_noise_std} * f.sim_noise_std + lsb * lsb / 12);
    if (f.sim_noise_std > 2 * lsb) {
      EXPECT_NEAR(sd, want_sd, 0.1 * want_sd) << f.name;
    } else {
      EXPECT_GT(sd, 0.1 * f.sim_noise_std) << f.name;
      EXPECT_LT(sd, f.sim_noise_std + lsb) << f.name;
    }
    EXPECT_NEAR(mean, f.sim_bias, 4 * want_sd / std::sqrt(samples) + lsb) << f.name;
    EXPECT_GT(f.sim_noise_std, 0) << f.name << ": the profile gives every field noise";
  }
}

TEST(BodyNode, LatencyDelaysTheSampleByTheProfilesLatencyInSimulatedTime) {
  // Ideal against non-ideal with no noise: the same run, the sample of the latter one physics
  // step (0.5 ms latency at 0.5 ms steps) older.
  Rig r;
  ASSERT_EQ(setup_node(r, false), "");
  profile::BodyStateNode node = r.profile.body;
  for (int k = 0; k < node.field_count(); ++k)
    node.fields[static_cast<size_t>(k)].sim_noise_std = 0;
  BodyNode late, now;
  std::string error;
  ASSERT_TRUE(late.configure(r.sim.model(), node, false, 1, &error)) << error;
  ASSERT_TRUE(now.configure(r.sim.model(), node, true, 1, &error)) << error;
  moving_start(r);
  late.reset(r.sim.data());
  now.reset(r.sim.data());
  late.start(0);
  now.start(0);
  const int steps_latency = static_cast<int>(
      std::lround(static_cast<double>(node.sim_latency_ns) * 1e-9 / r.sim.model()->opt.timestep));
  ASSERT_GE(steps_latency, 1);
  std::vector<double> xs;  // q:rootx after every physics step
  mjData* d = r.sim.data();
  can::CanFrame fl[body_state::kMaxClassicFrames], fn[body_state::kMaxClassicFrames];
  for (int k = 0; k < 40; ++k) {
    mj_step(r.sim.model(), d);
    late.record(d);
    now.record(d);
    xs.push_back(d->qpos[0]);
  }
  const int64_t t = 0;
  ASSERT_GT(late.poll(t, {}, fl), 0);
  ASSERT_GT(now.poll(t, {}, fn), 0);
  body_state::Sample sl, sn;
  int index = 0;
  uint8_t counter = 0;
  ASSERT_EQ(body_state::unpack_frame(node.layout, fl[0], &index, &counter, &sl),
            body_state::FrameCheck::kOk);
  ASSERT_EQ(body_state::unpack_frame(node.layout, fn[0], &index, &counter, &sn),
            body_state::FrameCheck::kOk);
  EXPECT_EQ(sn.value[0], body_state::to_raw(xs.back(), node.fields[0].range));
  EXPECT_EQ(sl.value[0], body_state::to_raw(xs[xs.size() - 1 - static_cast<size_t>(steps_latency)],
                                            node.fields[0].range));
}

TEST(BodyNode, SilentNodeSendsNothing) {
  Rig r;
  ASSERT_EQ(setup_node(r, true, {parse(test::load("cheetah"), "20 silent body for=30")}), "");
  const std::vector<Decoded> got = run_for(r, 40);  // 80 ms
  // 0..18 ms: 10 samples; 20..48 ms silent (15 periods); then 50..78 ms: 15 samples.
  EXPECT_EQ(got.size(), 25u);
  EXPECT_EQ(r.sim.body().counters().frames_lost, 15u * 2u);
}

TEST(BodyNode, StaleCounterRepeatsTheCounterWithFreshValues) {
  Rig s;
  ASSERT_EQ(setup_node(s, true, {parse(test::load("cheetah"), "10 stale-counter body")}), "");
  moving_start(s);
  const std::vector<Decoded> got = run_for(s, 20);
  ASSERT_EQ(got.size(), 20u);
  for (size_t t = 6; t < got.size(); ++t) {
    EXPECT_EQ(got[t].counters[0], got[5].counters[0]) << "period " << t;
    EXPECT_EQ(got[t].checks[0], body_state::FrameCheck::kOk);
  }
  EXPECT_NE(got[19].sample.value[0], got[5].sample.value[0]) << "values still move";
}

TEST(BodyNode, BadCrcFramesFailTheCrcCheck) {
  Rig s;
  ASSERT_EQ(setup_node(s, true, {parse(test::load("cheetah"), "10 bad-crc body for=10")}), "");
  const std::vector<Decoded> got = run_for(s, 20);
  ASSERT_EQ(got.size(), 20u);
  for (size_t t = 0; t < got.size(); ++t) {
    const bool faulted = t >= 5 && t < 10;
    for (body_state::FrameCheck c : got[t].checks) {
      EXPECT_EQ(c, faulted ? body_state::FrameCheck::kWrongCrc : body_state::FrameCheck::kOk)
          << "period " << t;
    }
  }
}

TEST(BodyNode, FrozenValuesKeepAValidCounterAndCrc) {
  Rig s;
  ASSERT_EQ(setup_node(s, true, {parse(test::load("cheetah"), "10 frozen body")}), "");
  moving_start(s);
  const std::vector<Decoded> got = run_for(s, 30);
  ASSERT_EQ(got.size(), 30u);
  for (size_t t = 6; t < got.size(); ++t) {
    EXPECT_EQ(got[t].checks[0], body_state::FrameCheck::kOk);
    EXPECT_EQ(got[t].counters[0], static_cast<int>(t % body_state::kCounterModulo));
    for (int k = 0; k < s.profile.body.field_count(); ++k) {
      EXPECT_EQ(got[t].sample.value[k], got[5].sample.value[k]) << "period " << t;
    }
  }
  EXPECT_GT(std::fabs(s.sim.data()->qpos[0] -
                      body_state::to_real(got[5].sample.value[0], s.profile.body.fields[0].range)),
            0.02)
      << "the robot moved on while the node froze";
}

TEST(BodyNode, TornSampleCarriesTwoCounters) {
  Rig s;
  ASSERT_EQ(setup_node(s, true, {parse(test::load("cheetah"), "10 torn body for=4")}), "");
  const std::vector<Decoded> got = run_for(s, 10);
  ASSERT_EQ(got.size(), 10u);
  ASSERT_EQ(got[5].counters.size(), 2u);
  for (size_t t = 0; t < got.size(); ++t) {
    const bool torn = t >= 5 && t < 7;
    for (body_state::FrameCheck c : got[t].checks) EXPECT_EQ(c, body_state::FrameCheck::kOk);
    if (torn) {
      EXPECT_EQ(got[t].counters[1], (got[t].counters[0] + 14) % 15) << "period " << t;
    } else {
      EXPECT_EQ(got[t].counters[1], got[t].counters[0]) << "period " << t;
    }
  }
}

TEST(BodyNode, BodyFaultGrammarIsCheckedInOneLine) {
  Rig r;
  ASSERT_EQ(setup_node(r, true, {}), "");
  Fault f;
  bool is_fault = false;
  std::string error;
  EXPECT_FALSE(parse_fault_line("10 torn bthigh", r.profile, &f, &is_fault, &error));
  EXPECT_NE(error.find("body-state node"), std::string::npos) << error;
  EXPECT_FALSE(parse_fault_line("10 stuck body", r.profile, &f, &is_fault, &error));
  EXPECT_NE(error.find("motor fault"), std::string::npos) << error;
  profile::RobotProfile no_body = r.profile;
  no_body.body.present = false;
  EXPECT_FALSE(parse_fault_line("10 frozen body", no_body, &f, &is_fault, &error));
  EXPECT_NE(error.find("no body_state node"), std::string::npos) << error;
  // A motor fault on `all` does not reach the node.
  Rig s;
  ASSERT_EQ(setup_node(s, true, {parse(r.profile, "0 silent all")}), "");
  EXPECT_EQ(run_for(s, 5).size(), 5u);
}

// Every field of both profiles' nodes reads what the trainer's observation holds under the same
// element name (host_layout), from the same MuJoCo state, to half a code.
TEST(BodyNode, FieldsEqualTheTrainersObservationElementsOfTheSameName) {
  struct Robot {
    const char* name;
    envs::Robot robot;
  };
  for (const Robot& rb :
       {Robot{"cheetah", envs::Robot::kCheetah}, Robot{"quadruped", envs::Robot::kQuadruped}}) {
    SCOPED_TRACE(rb.name);
    Rig r;
    ASSERT_EQ(setup_node(r, true), "");
    profile::RobotProfile p = test::load(rb.name);
    ASSERT_TRUE(p.body.present);
    const std::shared_ptr<const envs::RobotModel> rm = envs::load_robot(rb.robot);
    const envs::HostLayout layout = envs::host_layout(*rm);
    // The trainer's model and state (actuators on: the simbus's copy only disables them).
    mjData* d = mj_makeData(rm->mj());
    for (int k = 0; k < 50; ++k) mj_step(rm->mj(), d);  // falling and touching the ground
    std::vector<float> obs(static_cast<size_t>(rm->spec().obs_dim));
    envs::write_observation(*rm, d, obs);
    BodyNode n;
    std::string error;
    ASSERT_TRUE(n.configure(rm->mj(), p.body, true, 1, &error)) << error;
    n.reset(d);
    for (int k = 0; k < p.body.field_count(); ++k) {
      const profile::BodyField& f = p.body.fields[static_cast<size_t>(k)];
      const auto it = std::find(layout.observation.begin(), layout.observation.end(), f.name);
      ASSERT_NE(it, layout.observation.end()) << f.name << " is not a trainer observation element";
      const float want = obs[static_cast<size_t>(it - layout.observation.begin())];
      EXPECT_NEAR(n.true_value(k), want, 1e-5 * (1 + std::fabs(want))) << f.name;
    }
    mj_deleteData(d);
  }
}

TEST(BodyNode, UnknownFieldIsOneClearError) {
  Rig r;
  ASSERT_EQ(setup_node(r, true, {}), "");
  BodyFieldBinding b;
  std::string error;
  EXPECT_FALSE(bind_body_field(r.sim.model(), "q:nosuchjoint", &b, &error));
  EXPECT_NE(error.find("nosuchjoint"), std::string::npos);
  EXPECT_EQ(error.find('\n'), std::string::npos);
  EXPECT_FALSE(bind_body_field(r.sim.model(), "heading:torso", &b, &error));
  EXPECT_TRUE(bind_body_field(r.sim.model(), "qd:rooty", &b, &error)) << error;
}

}  // namespace
}  // namespace dodont::simbus
