// Offline datasets: episode layout of the collected transitions, s' against the next s, the
// stored MuJoCo state against the observations, the file round trip, and refused files.
#include "offline/dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "checkpoint/checkpoint_io.h"
#include "dodont/model_writer.h"
#include "envs/env.h"
#include "envs/observation.h"
#include "envs/robot_model.h"
#include "nn/checkpoint.h"

namespace dodont::offline {
namespace {

namespace fs = std::filesystem;

// A scratch folder removed at the end of the test.
struct TempDir {
  TempDir() {
    path = fs::temp_directory_path() /
           ("dodont_offline_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
  fs::path path;
};

Dataset small(envs::Robot robot, int episodes = 3, int length = 50, uint64_t seed = 5) {
  CollectConfig c;
  c.robot = robot;
  c.episodes = episodes;
  c.episode_length = length;
  c.seed = seed;
  return collect(c);
}

std::vector<float> row(const std::vector<float>& m, int cols, int64_t t) {
  const auto* p = m.data() + t * cols;
  return std::vector<float>(p, p + cols);
}

// The message of the runtime_error f throws ("" when it throws none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(Collect, WholeEpisodesOfTheGivenLengthWithTheirBoundaries) {
  const Dataset d = small(envs::Robot::kPointMass, 3, 50);
  EXPECT_EQ(d.env, "point_mass");
  EXPECT_EQ(d.policy, "random");
  ASSERT_EQ(d.transitions(), 150);
  EXPECT_EQ(d.episodes(), 3);
  EXPECT_EQ(d.obs.size(), 150u * static_cast<size_t>(d.obs_dim));
  EXPECT_EQ(d.action.size(), 150u * static_cast<size_t>(d.action_dim));
  EXPECT_EQ(d.final_qpos.size(), 3u * static_cast<size_t>(d.nq));
  for (int64_t t = 0; t < 150; ++t) {
    EXPECT_EQ(d.episode[static_cast<size_t>(t)], t / 50) << t;
    EXPECT_EQ(d.done[static_cast<size_t>(t)], t % 50 == 49 ? 1.0f : 0.0f) << t;
  }
}

TEST(Collect, NextObservationIsTheNextTransitionsObservationInsideAnEpisode) {
  const Dataset d = small(envs::Robot::kCheetah, 2, 60);
  int boundaries = 0;
  for (int64_t t = 0; t + 1 < d.transitions(); ++t) {
    if (d.done[static_cast<size_t>(t)] == 0.0f) {
      EXPECT_EQ(row(d.next_obs, d.obs_dim, t), row(d.obs, d.obs_dim, t + 1)) << t;
    } else {
      // A reset: the next episode starts elsewhere.
      EXPECT_NE(row(d.next_obs, d.obs_dim, t), row(d.obs, d.obs_dim, t + 1)) << t;
      ++boundaries;
    }
  }
  EXPECT_EQ(boundaries, 1);
}

TEST(Collect, ActionsAreUniformInTheBoundsAndTheSeedFixesTheData) {
  const Dataset d = small(envs::Robot::kCheetah, 2, 100, 9);
  double sum = 0.0, lo = 1.0, hi = -1.0;
  for (float a : d.action) {
    sum += a;
    lo = std::min<double>(lo, a);
    hi = std::max<double>(hi, a);
  }
  EXPECT_NEAR(sum / static_cast<double>(d.action.size()), 0.0, 0.1);  // 1200 draws
  EXPECT_LT(lo, -0.95);
  EXPECT_GT(hi, 0.95);
  const Dataset again = small(envs::Robot::kCheetah, 2, 100, 9);
  EXPECT_EQ(again.obs, d.obs);
  EXPECT_EQ(again.action, d.action);
  EXPECT_NE(small(envs::Robot::kCheetah, 2, 100, 10).action, d.action);
}

// The stored MuJoCo state reproduces the observation (to f32 rounding), so frames rendered
// from it show the recorded states; the final state gives the episode's last s'. The quadruped's
// acceleration-stage sensors (accelerometer, toe forces and torques) come from the env step's last
// mj_step2 under the action, not from the state alone, and are left out.
TEST(Collect, StoredPhysicsStateGivesTheObservation) {
  for (envs::Robot robot : {envs::Robot::kCheetah, envs::Robot::kQuadruped}) {
    const Dataset d = small(robot, 2, 30);
    envs::Env env(envs::load_robot(robot));
    env.reset(0);
    mjData* data = env.mj_data();
    auto from_state = [&](int k) {
      namespace q = envs::quadruped_obs;
      return robot != envs::Robot::kQuadruped || k < q::kImu ||
             (k >= q::kImu + 3 && k < q::kForceTorque);
    };
    auto check = [&](const std::vector<float>& qpos, const std::vector<float>& qvel,
                     const std::vector<float>& act, int64_t i, const std::vector<float>& want) {
      for (int k = 0; k < d.nq; ++k) data->qpos[k] = qpos[static_cast<size_t>(i * d.nq + k)];
      for (int k = 0; k < d.nv; ++k) data->qvel[k] = qvel[static_cast<size_t>(i * d.nv + k)];
      for (int k = 0; k < d.na; ++k) data->act[k] = act[static_cast<size_t>(i * d.na + k)];
      env.refresh_observation();
      for (int k = 0; k < d.obs_dim; ++k) {
        if (!from_state(k)) continue;
        const float w = want[static_cast<size_t>(k)];
        EXPECT_NEAR(env.observation()[static_cast<size_t>(k)], w, 1e-3 * (1.0 + std::fabs(w)))
            << d.env << " row " << i << " element " << k;
      }
    };
    for (int64_t t : {int64_t{0}, int64_t{17}, int64_t{31}})
      check(d.qpos, d.qvel, d.act, t, row(d.obs, d.obs_dim, t));
    for (int64_t e = 0; e < 2; ++e)
      check(d.final_qpos, d.final_qvel, d.final_act, e,
            row(d.next_obs, d.obs_dim, (e + 1) * d.episode_length - 1));
  }
}

TEST(Collect, BadConfigIsRefused) {
  CollectConfig c;
  c.episodes = 0;
  EXPECT_NE(error_of([&] { collect(c); }).find("--episodes"), std::string::npos);
  c.episodes = 1;
  c.policy = "expert";
  EXPECT_NE(error_of([&] { collect(c); }).find("--policy"), std::string::npos);
  c.policy = "random";
  c.episode_length = 0;
  EXPECT_NE(error_of([&] { collect(c); }).find("--episode-length"), std::string::npos);
}

TEST(DatasetFile, RoundTripsArraysAndMetadata) {
  TempDir dir;
  const Dataset d = small(envs::Robot::kQuadruped, 2, 20, 3);
  ASSERT_GT(d.na, 0);  // the quadruped's servos carry activations
  const std::string path = dir.file("q.dodont");
  write_dataset(path, d, "dataset_test");
  const Dataset r = read_dataset(path);
  EXPECT_EQ(r.env, d.env);
  EXPECT_EQ(r.policy, d.policy);
  EXPECT_EQ(r.seed, d.seed);
  EXPECT_EQ(r.obs_dim, d.obs_dim);
  EXPECT_EQ(r.action_dim, d.action_dim);
  EXPECT_EQ(r.episode_length, d.episode_length);
  EXPECT_EQ(r.action_repeat, d.action_repeat);
  EXPECT_EQ(r.nq, d.nq);
  EXPECT_EQ(r.nv, d.nv);
  EXPECT_EQ(r.na, d.na);
  EXPECT_EQ(r.obs, d.obs);
  EXPECT_EQ(r.action, d.action);
  EXPECT_EQ(r.next_obs, d.next_obs);
  EXPECT_EQ(r.episode, d.episode);
  EXPECT_EQ(r.done, d.done);
  EXPECT_EQ(r.qpos, d.qpos);
  EXPECT_EQ(r.qvel, d.qvel);
  EXPECT_EQ(r.act, d.act);
  EXPECT_EQ(r.final_qpos, d.final_qpos);
  EXPECT_EQ(r.final_qvel, d.final_qvel);
  EXPECT_EQ(r.final_act, d.final_act);
  // The point mass has no activations: no act tensors, and it still round-trips.
  const Dataset p = small(envs::Robot::kPointMass, 1, 10);
  write_dataset(dir.file("p.dodont"), p, "dataset_test");
  EXPECT_EQ(read_dataset(dir.file("p.dodont")).obs, p.obs);
}

TEST(DatasetFile, DamagedTruncatedOrForeignFilesAreRefusedWithTheirPath) {
  TempDir dir;
  const std::string good = dir.file("good.dodont");
  write_dataset(good, small(envs::Robot::kPointMass, 2, 10), "dataset_test");
  const std::vector<char> bytes = read_bytes(good);

  std::vector<char> damaged = bytes;
  damaged[damaged.size() / 2] ^= 0x5a;
  write_bytes(dir.file("damaged.dodont"), damaged);
  const std::string e1 = error_of([&] { read_dataset(dir.file("damaged.dodont")); });
  EXPECT_EQ(e1.rfind(dir.file("damaged.dodont") + ": ", 0), 0u) << e1;

  write_bytes(
      dir.file("short.dodont"),
      std::vector<char>(bytes.begin(), bytes.begin() + static_cast<long>(bytes.size() / 3)));
  const std::string e2 = error_of([&] { read_dataset(dir.file("short.dodont")); });
  EXPECT_EQ(e2.rfind(dir.file("short.dodont") + ": ", 0), 0u) << e2;

  ModelWriter w;
  w.set_string("dodont.kind", "replay");
  std::vector<uint8_t> other;
  std::string error;
  ASSERT_TRUE(w.finish(&other, &error)) << error;
  ASSERT_TRUE(write_file_atomic(dir.file("replay.dodont"), other, &error)) << error;
  const std::string e3 = error_of([&] { read_dataset(dir.file("replay.dodont")); });
  EXPECT_NE(e3.find("not a dataset"), std::string::npos) << e3;

  const std::string e4 = error_of([&] { read_dataset(dir.file("missing.dodont")); });
  EXPECT_NE(e4.find("missing.dodont"), std::string::npos) << e4;
  for (const std::string& e : {e1, e2, e3, e4}) EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST(DatasetFile, InconsistentDatasetIsNotWritten) {
  TempDir dir;
  const Dataset d = small(envs::Robot::kPointMass, 2, 10);
  const std::string path = dir.file("bad.dodont");
  Dataset moved = d;
  moved.done[4] = 1.0f;  // an episode boundary off the L-step grid
  EXPECT_NE(error_of([&] { write_dataset(path, moved, "t"); }).find("transition 4"),
            std::string::npos);
  Dataset wide = d;
  wide.action[3] = 1.5f;
  EXPECT_NE(error_of([&] { write_dataset(path, wide, "t"); }).find("[-1, 1]"), std::string::npos);
  Dataset cut = d;
  cut.next_obs.pop_back();
  EXPECT_NE(error_of([&] { write_dataset(path, cut, "t"); }).find("dataset/next_obs"),
            std::string::npos);
  Dataset other = d;
  other.env = "cheetah";  // point-mass dims under the cheetah's name
  EXPECT_NE(error_of([&] { write_dataset(path, other, "t"); }).find("cheetah"), std::string::npos);
  EXPECT_FALSE(fs::exists(path));
}

// A trained METRA cheetah (width 64, 300 epochs) from the repository's test data.
std::string trained_cheetah() {
  const char* dir = std::getenv("DODONT_SOURCE_DIR");
  return std::string(dir != nullptr ? dir : ".") +
         "/tests/simbus/testdata/cheetah_metra_w64.dodont";
}

// --policy skills: every action is the checkpoint's policy on (s, the episode's z), z is a unit
// vector fixed within an episode, and the file keeps z and round-trips it.
TEST(Collect, SkillsRunTheCheckpointsPolicyOnOneSkillAnEpisode) {
  CollectConfig c;
  c.robot = envs::Robot::kCheetah;
  c.episodes = 3;
  c.episode_length = 40;
  c.seed = 2;
  c.policy = "skills";
  c.checkpoint = trained_cheetah();
  const Dataset d = collect(c);
  ASSERT_GT(d.skill_dim, 0);
  ASSERT_EQ(d.skill.size(), size_t{3} * static_cast<size_t>(d.skill_dim));
  checkpoint::LoadedFile f;
  checkpoint::load_file(c.checkpoint, &f);
  nn::Sequential policy;
  std::string error;
  ASSERT_TRUE(nn::read_sequential(f.model, "policy", &policy, &error)) << error;
  nn::Matrix in(d.obs_dim + d.skill_dim, 1);
  double moved = 0;
  for (int64_t e = 0; e < 3; ++e) {
    const std::vector<float> z = row(d.skill, d.skill_dim, e);
    double norm2 = 0;
    for (float v : z) norm2 += double{v} * v;
    EXPECT_NEAR(norm2, 1.0, 1e-5);
    for (int64_t t = e * 40; t < (e + 1) * 40; ++t) {
      const std::vector<float> s = row(d.obs, d.obs_dim, t);
      for (int k = 0; k < d.obs_dim; ++k) in(k, 0) = s[static_cast<size_t>(k)];
      for (int k = 0; k < d.skill_dim; ++k) in(d.obs_dim + k, 0) = z[static_cast<size_t>(k)];
      const nn::ConstView y = policy.forward(in);
      const std::vector<float> a = row(d.action, d.action_dim, t);
      for (int k = 0; k < d.action_dim; ++k) EXPECT_EQ(a[static_cast<size_t>(k)], y(k, 0));
    }
    moved += std::fabs(d.next_obs[static_cast<size_t>(((e + 1) * 40 - 1) * d.obs_dim)] -
                       d.obs[static_cast<size_t>(e * 40 * d.obs_dim)]);
  }
  EXPECT_GT(moved, 0.1);  // the trained skills move the cheetah
  EXPECT_NE(row(d.skill, d.skill_dim, 0), row(d.skill, d.skill_dim, 1));
  TempDir dir;
  write_dataset(dir.file("s.dodont"), d, "dataset_test");
  const Dataset r = read_dataset(dir.file("s.dodont"));
  EXPECT_EQ(r.policy, "skills");
  EXPECT_EQ(r.skill_dim, d.skill_dim);
  EXPECT_EQ(r.skill, d.skill);
  EXPECT_EQ(r.action, d.action);
}

TEST(Collect, SkillsNeedACheckpointOfTheSameRobot) {
  CollectConfig c;
  c.robot = envs::Robot::kQuadruped;
  c.episodes = 1;
  c.policy = "skills";
  EXPECT_NE(error_of([&] { collect(c); }).find("--checkpoint"), std::string::npos);
  c.checkpoint = trained_cheetah();
  EXPECT_NE(error_of([&] { collect(c); }).find("skills of the cheetah, not the quadruped"),
            std::string::npos);
  c.robot = envs::Robot::kCheetah;
  c.policy = "random";
  EXPECT_NE(error_of([&] { collect(c); }).find("--checkpoint is for --policy skills"),
            std::string::npos);
}

// --protocol dmc (HILP's view of ExORL): s without the global position, action repeat 1, and the
// file says so; skills and the point mass are refused under it.
TEST(Collect, StockDmcProtocolRoundTrips) {
  CollectConfig c;
  c.robot = envs::Robot::kCheetah;
  c.episodes = 2;
  c.episode_length = 30;
  c.protocol = envs::Protocol::kStockDmc;
  const Dataset d = collect(c);
  EXPECT_EQ(d.protocol, "dmc");
  EXPECT_EQ(d.obs_dim, 17);
  EXPECT_EQ(d.action_repeat, 1);
  TempDir dir;
  write_dataset(dir.file("d.dodont"), d, "dataset_test");
  const Dataset r = read_dataset(dir.file("d.dodont"));
  EXPECT_EQ(r.protocol, "dmc");
  EXPECT_EQ(r.obs, d.obs);
  Dataset wrong = d;
  wrong.action_repeat = 2;
  EXPECT_NE(
      error_of([&] { write_dataset(dir.file("w.dodont"), wrong, "t"); }).find("action repeat"),
      std::string::npos);
  c.policy = "skills";
  c.checkpoint = trained_cheetah();
  EXPECT_NE(error_of([&] { collect(c); }).find("--protocol metra"), std::string::npos);
  c.policy = "random";
  c.checkpoint.clear();
  c.robot = envs::Robot::kPointMass;
  EXPECT_NE(error_of([&] { collect(c); }).find("--protocol dmc"), std::string::npos);
}

}  // namespace
}  // namespace dodont::offline
