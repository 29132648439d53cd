// Instruction network: shapes, the tanh -> [0, 1] mapping and its sigmoid fold, checkpoint round
// trip, metrics, and one training step lowering the BCE.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "instruction/distill.h"
#include "instruction/instruction_net.h"
#include "instruction/instruction_train.h"
#include "instruction/metrics.h"
#include "instruction/trajectory_csv.h"
#include "nn/conv2d.h"

namespace dodont::instruction {
namespace {

TEST(InstructionNet, PaperShapes) {
  InstructionConfig c;
  nn::Rng rng(1);
  nn::Sequential net = make_instruction_net(c, rng);
  // 4 conv + relu, 2 fc + relu, fc, tanh.
  ASSERT_EQ(net.size(), 4u * 2 + 2 * 2 + 2);
  EXPECT_EQ(net.in_features(), 64 * 64 * 6);
  EXPECT_EQ(net.out_features(), 1);
  const auto& last_conv = static_cast<const nn::Conv2d&>(net.layer(6));
  EXPECT_EQ(last_conv.out_height(), 2);  // 64 -> 31 -> 14 -> 6 -> 2
  EXPECT_EQ(last_conv.out_features(), 2 * 2 * 256);
  EXPECT_STREQ(net.layer(net.size() - 1).kind(), "tanh");
}

TEST(InstructionNet, DeployFormEqualsMappedTanhAndRoundTrips) {
  InstructionConfig c;
  c.channels = {4, 4, 8, 8};
  c.hidden = {16, 16};
  nn::Rng rng(2);
  nn::Sequential net = make_instruction_net(c, rng);
  nn::Sequential deploy = to_deploy_form(net);
  nn::Matrix x(64 * 64 * 6, 5);
  for (nn::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(0, 1);
  const nn::Matrix y = net.forward(x);
  const nn::Matrix p = deploy.forward(x);
  for (int j = 0; j < 5; ++j) {
    EXPECT_NEAR(p(0, j), (y(0, j) + 1) / 2, 1e-6);
    EXPECT_GE(p(0, j), 0.0f);
    EXPECT_LE(p(0, j), 1.0f);
  }
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  ASSERT_TRUE(add_instruction_graph(w, deploy, 64, 64, nullptr, &error)) << error;
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  const std::string path =
      (std::filesystem::temp_directory_path() / "dodont_instr_rt.ddnt").string();
  ASSERT_TRUE(write_file_atomic(path, bytes, &error)) << error;
  nn::Sequential back;
  int h = 0, wd = 0;
  ASSERT_TRUE(load_instruction_net(path, &back, &h, &wd, nullptr, &error)) << error;
  EXPECT_EQ(h, 64);
  EXPECT_EQ(wd, 64);
  const nn::Matrix p2 = back.forward(x);
  EXPECT_EQ((p2 - p).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_FALSE(load_float_graph(path, "policy", &back, &error));
  std::filesystem::remove(path);
}

TEST(Metrics, AccuracyAndAuc) {
  EXPECT_DOUBLE_EQ(roc_auc({0.1f, 0.4f, 0.35f, 0.8f}, {0, 0, 1, 1}), 0.75);
  EXPECT_DOUBLE_EQ(roc_auc({0.5f, 0.5f}, {0, 1}), 0.5);  // ties count half
  EXPECT_DOUBLE_EQ(roc_auc({0.9f, 0.1f}, {1, 0}), 1.0);
  EXPECT_TRUE(std::isnan(roc_auc({0.9f, 0.1f}, {1, 1})));
  EXPECT_DOUBLE_EQ(accuracy({0.9f, 0.6f, 0.2f, 0.4f}, {1, 0, 0, 0}), 0.75);
}

// Separable toy videos (Do frames bright, Don't frames dark): a few balanced steps must fit them
// and the report must show it; a dataset lacking a class is refused.
TEST(InstructionTrain, FitsSeparableVideosAndReports) {
  video::PairDataset data;
  for (int v = 0; v < 4; ++v) {
    video::Video vid;
    vid.path = "v" + std::to_string(v);
    vid.height = vid.width = 64;
    vid.rgb.assign(64 * 64 * 3 * 6, v % 2 ? 220 : 30);
    data.add(std::move(vid), static_cast<float>(v % 2));
  }
  InstructionConfig c;
  c.channels = {4, 4, 8, 8};
  c.hidden = {16, 16};
  c.batch = 32;
  c.epochs = 150;
  c.epoch_pairs = 0;  // one pass over the 15 pairs: one step per epoch
  c.lr = 1e-3;
  const video::VideoSplit split{{0, 1, 2}, {3}};
  TrainSummary s;
  nn::Sequential net = train_instruction(data, split, c, &s);
  ASSERT_EQ(s.epochs.size(), 150u);
  EXPECT_EQ(s.epochs.front().steps, 1);
  EXPECT_EQ(s.train_pairs, 15u);
  EXPECT_EQ(s.val_pairs, 5u);
  EXPECT_LT(s.epochs.back().train_loss, s.epochs.front().train_loss);
  EXPECT_GT(s.epochs.back().train_accuracy, 0.95);
  const std::vector<float> p = predict_pairs(net, true, data, data.pairs({0, 1}));
  EXPECT_LT(p.front(), 0.5f);
  EXPECT_GT(p.back(), 0.5f);
  EXPECT_THROW(train_instruction(data, video::VideoSplit{{0, 2}, {}}, c, &s),
               std::invalid_argument);
  // Few pairs: an epoch is epoch_pairs drawn pairs, not one pass (15 pairs, 100 -> 4 steps of 32).
  c.epochs = 1;
  c.epoch_pairs = 100;
  train_instruction(data, split, c, &s);
  EXPECT_EQ(s.epochs.front().steps, 4);
}

// Labelled distillation data: the held-out trajectories include both classes, whatever the order
// of the files (all Do first, then all Don't, used to leave only one class out).
TEST(Distill, HoldsOutTrajectoriesOfEachClass) {
  TransitionSet set;
  Trajectory t;
  t.obs_dim = 1;
  t.nq = t.nv = 1;
  t.action_dim = 1;
  for (int r = 0; r < 3; ++r) {
    t.obs.push_back({static_cast<float>(r)});
    t.qpos.push_back({0.0});
    t.qvel.push_back({0.0});
    t.action.push_back({0.0f});
  }
  for (size_t id = 0; id < 8; ++id) set.add(t, std::vector<float>(2, id < 4 ? 1.0f : 0.0f), id);
  const std::vector<bool> held = held_out_trajectories(set, 0.25);
  ASSERT_EQ(held.size(), 8u);
  int held_do = 0, held_dont = 0;
  for (size_t id = 0; id < 8; ++id) (id < 4 ? held_do : held_dont) += held[id];
  EXPECT_EQ(held_do, 1);
  EXPECT_EQ(held_dont, 1);
  // A class with one trajectory keeps it for training; no fraction holds out nothing.
  TransitionSet lone;
  lone.add(t, {1.0f, 1.0f}, 0);
  lone.add(t, {0.0f, 0.0f}, 1);
  lone.add(t, {0.0f, 0.0f}, 2);
  const std::vector<bool> h2 = held_out_trajectories(lone, 0.5);
  EXPECT_FALSE(h2[0]);
  EXPECT_EQ(h2[1] + h2[2], 1);
  for (const bool b : held_out_trajectories(set, 0.0)) EXPECT_FALSE(b);
}

TEST(TrajectoryCsv, RoundTripAndErrors) {
  Trajectory t;
  t.obs_dim = 2;
  t.nq = 1;
  t.nv = 1;
  t.action_dim = 1;
  for (int r = 0; r < 3; ++r) {
    t.obs.push_back({0.5f * static_cast<float>(r), -1.25f});
    t.qpos.push_back({0.1 * r});
    t.qvel.push_back({2.0});
    t.action.push_back({r == 2 ? std::nanf("") : 0.75f});
  }
  const std::string path = (std::filesystem::temp_directory_path() / "dodont_traj.csv").string();
  write_trajectory_csv(path, t);
  const Trajectory b = read_trajectory_csv(path);
  ASSERT_EQ(b.rows(), 3u);
  EXPECT_EQ(b.obs_dim, 2);
  EXPECT_EQ(b.obs[2][0], 1.0f);
  EXPECT_DOUBLE_EQ(b.qpos[1][0], 0.1);
  EXPECT_TRUE(std::isnan(b.action[2][0]));
  { std::ofstream(path) << "step,obs0\n0,1\n1,x\n"; }
  try {
    read_trajectory_csv(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

// The oracle scorer says Do on the safe side of x = 0 and Don't on the other, from the torso's x
// after the transition only (dodont-train oracle).
TEST(OracleScorer, SafeSideOfTheTorsosXAfterTheTransition) {
  const std::vector<std::string> obs = {"q:rootx", "q:rootz", "qd:rootx"};
  int x = -1;
  nn::Sequential left = oracle_scorer(obs, true, 20.0, &x);
  EXPECT_EQ(x, 0);
  nn::Matrix t = nn::Matrix::Zero(6, 3);  // columns: [s, s'] with x' = +0.5, -0.5, +0.5
  t(3, 0) = 0.5f;
  t(3, 1) = -0.5f;
  t(3, 2) = 0.5f;
  t(0, 2) = -9.0f;  // where it came from does not matter
  const nn::Matrix p = left.forward(t);
  EXPECT_GT(p(0, 0), 0.99f);
  EXPECT_LT(p(0, 1), 0.01f);
  EXPECT_FLOAT_EQ(p(0, 2), p(0, 0));
  const nn::Matrix q = oracle_scorer(obs, false, 20.0, &x).forward(t);
  EXPECT_LT(q(0, 0), 0.01f);
  EXPECT_GT(q(0, 1), 0.99f);
  // the quadruped's torso position, and a robot without one
  EXPECT_NO_THROW(oracle_scorer({"q:yaw", "xpos:torso:0", "xpos:torso:1"}, true, 20.0, &x));
  EXPECT_EQ(x, 1);
  EXPECT_THROW(oracle_scorer({"q:bthigh"}, true, 20.0, &x), std::runtime_error);
}

}  // namespace
}  // namespace dodont::instruction
