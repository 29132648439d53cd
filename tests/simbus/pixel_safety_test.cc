// The instruction network itself on the simulated robot: a trained DoDont cheetah skill under
// dodont-run's live loop on the lockstep simbus, its safety scored from camera frames by the
// pixel network trained on the Do's and Don'ts videos, exported to 8x8 integers next to the
// policy (issue: safety from the camera).
//
// testdata/cheetah_instruction.dodont: `dodont-train instruction` on 16 run-forward Do and 16
// random-action Don't videos (tools/repro/cheetah_run.sh, the network the state scorer
// testdata/cheetah_scorer.dodont was distilled from; held-out accuracy 0.948, AUC 0.981), with its
// camera record (side camera, 64x64, the model's floor). The policy is
// testdata/cheetah_dodont_w256.dodont (trained with that scorer).
//
// Calibration: the network's 8x8 ranges come from frames the simulated robot's own camera
// filmed (a SimCamera recording a forward and a backward run under the state scorer), as a team
// would calibrate on its robot's camera; the policy's rows are its rollout calibration file.
// Frames travel from the SimCamera to the runner over an AF_UNIX SOCK_SEQPACKET socket pair, the
// transport of dodont-run --camera simbus:PATH.
#include <gtest/gtest.h>
#include <sys/socket.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "camera/frame_socket.h"
#include "dodont/metadata.h"
#include "export/calibration.h"
#include "export/export.h"
#include "export/runner_metadata.h"
#include "return_gap.h"
#include "rig.h"
#include "runner/frame_log.h"
#include "runner/replay.h"
#include "runner/runner.h"
#include "sim_camera.h"

namespace dodont::simbus {
namespace {

using test::read_bytes;
using test::write_bytes;
std::string source(const std::string& rel) {
  return test::source_path(rel);
}

// The camera record the instruction checkpoint was trained with.
std::string trained_record() {
  std::vector<uint8_t> bytes =
      read_bytes(source("tests/simbus/testdata/cheetah_instruction.dodont"));
  Model m{};
  Error err{};
  EXPECT_EQ(model_load(bytes.data(), bytes.size(), &m, &err), Status::kOk) << err.message;
  std::vector<std::string> rec;
  std::string error;
  EXPECT_TRUE(metadata::read_strings(m, "instruction.camera", &rec, &error)) << error;
  return rec.empty() ? std::string() : rec[0];
}

struct CheetahModel {
  mjModel* m = nullptr;
  CheetahModel() {
    char err[300] = "";
    m = mj_loadXML(source("models/mjcf/cheetah.xml").c_str(), nullptr, err, sizeof err);
    EXPECT_NE(m, nullptr) << err;
  }
  ~CheetahModel() { mj_deleteModel(m); }
};

ReturnGapOptions safe_side_options(const std::string& model, const std::string& skill) {
  ReturnGapOptions o;
  o.profile_path = source("models/profiles/cheetah.json");
  o.model_path = model;
  o.checkpoint_path = source("tests/simbus/testdata/cheetah_dodont_w256.dodont");
  o.skill_name = skill;
  o.task = "run";
  o.start_x = 3.0;
  o.episode_steps = 500;
  return o;
}

// The state-scorer deployable (as trained_gap_test's), for the calibration runs.
std::string export_with(const std::vector<exporter::Checkpoint>& ckpts,
                        const exporter::CalibrationSet& calib, const std::string& name) {
  exporter::ExportOptions eo;
  std::string error;
  EXPECT_TRUE(exporter::read_named_skills(
      source("tests/simbus/testdata/cheetah_dodont_w256.skills.json"), &eo.skills, &error))
      << error;
  std::vector<uint8_t> model;
  exporter::Report report;
  EXPECT_TRUE(exporter::export_model(ckpts, calib, eo, &model, &report, &error)) << error;
  EXPECT_TRUE(report.pass) << report.to_table();
  std::printf("%s", report.to_table().c_str());
  const std::string out = testing::TempDir() + "/" + name;
  write_bytes(model, out);
  return out;
}

exporter::CalibrationSet policy_calibration() {
  exporter::CalibrationSet calib;
  std::string error;
  EXPECT_TRUE(exporter::read_calibration(
      source("tests/simbus/testdata/cheetah_dodont_w256.calib.dodont"), &calib, &error))
      << error;
  return calib;
}

// Frames of a forward and a backward run filmed by the simulated robot's camera (state scorer
// deployed, so the runs are the ones the pixel scorer will see), as consecutive-frame pairs.
exporter::InputRows filmed_pairs() {
  std::vector<exporter::Checkpoint> ckpts = {
      {"cheetah_dodont_w256",
       read_bytes(source("tests/simbus/testdata/cheetah_dodont_w256.dodont"))},
      {"cheetah_scorer", read_bytes(source("tests/simbus/testdata/cheetah_scorer.dodont"))}};
  const std::string state_model = export_with(ckpts, policy_calibration(), "state_scorer.ddnt");
  CheetahModel cm;
  exporter::InputRows rows;
  for (const char* skill : {"run1", "run_backward1", "flip1"}) {
    SimCamera cam;
    std::string error;
    EXPECT_TRUE(cam.open(cm.m, "cheetah", trained_record(), 20000000, nullptr, &error)) << error;
    cam.keep_frames(true);
    ReturnGapOptions o = safe_side_options(state_model, skill);
    o.episode_steps = 200;
    o.camera_offer = [&](const mjData* d, int64_t t, std::string* e) { return cam.offer(d, t, e); };
    ReturnGapResult r;
    EXPECT_TRUE(compare_trained(o, &r, &error)) << error;
    const size_t fb = static_cast<size_t>(cam.width() * cam.height() * 3);
    const size_t n = cam.kept().size() / fb;
    for (size_t i = 0; i + 1 < n; i += 2) {  // every other pair: 100 per run
      std::vector<double> row(2 * fb);
      const uint8_t* a = cam.kept().data() + i * fb;
      const uint8_t* b = a + fb;
      for (size_t p = 0; p < fb / 3; ++p) {
        for (size_t c = 0; c < 3; ++c) {
          row[6 * p + c] = a[3 * p + c] / 255.0;
          row[6 * p + 3 + c] = b[3 * p + c] / 255.0;
        }
      }
      rows.push_back({std::move(row)});
    }
  }
  return rows;
}

// Policy and pixel scorer in one deployable.
const std::string& pixel_model() {
  static const std::string path = [] {
    exporter::CalibrationSet calib = policy_calibration();
    calib.graphs["instruction"] = filmed_pairs();
    std::vector<exporter::Checkpoint> ckpts = {
        {"cheetah_dodont_w256",
         read_bytes(source("tests/simbus/testdata/cheetah_dodont_w256.dodont"))},
        {"cheetah_instruction",
         read_bytes(source("tests/simbus/testdata/cheetah_instruction.dodont"))}};
    return export_with(ckpts, calib, "pixel_scorer.ddnt");
  }();
  return path;
}

struct PixelRun {
  ReturnGapResult r;
  std::string record;  // what the receiver got from the SimCamera
};

// The skill from 3 m on the safe side for 10 s, scored from the simulated camera's frames.
// stop_after_ns > 0: the camera stops sending frames that long after its first one.
PixelRun pixel_run(const std::string& skill, int64_t stop_after_ns = 0,
                   runner::FrameLogWriter* frame_log = nullptr,
                   can::CandumpWriter* bus_log = nullptr) {
  PixelRun out;
  int sv[2];
  EXPECT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
  camera::FrameSocketSender sender;
  sender.adopt(sv[0]);
  CheetahModel cm;
  SimCamera cam;
  std::string error;
  EXPECT_TRUE(cam.open(cm.m, "cheetah", trained_record(), 20000000, &sender, &error)) << error;
  camera::FrameSocketReceiver receiver(sv[1],
                                       {cam.width(), cam.height(), camera::PixelFormat::kRgb24});
  EXPECT_TRUE(receiver.configure(&error)) << error;
  out.record = receiver.camera_record();
  ReturnGapOptions o = safe_side_options(pixel_model(), skill);
  int64_t first = -1;
  o.camera_offer = [&](const mjData* d, int64_t t, std::string* e) {
    if (first < 0) first = t;
    if (stop_after_ns > 0 && t - first > stop_after_ns) return true;
    return cam.offer(d, t, e);
  };
  o.camera = &receiver;
  o.frame_log = frame_log;
  o.bus_log = bus_log;
  EXPECT_TRUE(compare_trained(o, &out.r, &error)) << error;
  std::printf(
      "pixel safety, skill %s from x +3.0 m: %llu camera frames, %llu stale steps, %llu fallback "
      "steps, first at runner step %lld (%.2f s) at torso x %+.3f m; torso x least %+.3f, end "
      "%+.3f m; env (no monitor) ends at %+.3f m; runner step us live mean %.1f, back to back "
      "%.2f\n",
      skill.c_str(), static_cast<unsigned long long>(out.r.camera_frames),
      static_cast<unsigned long long>(out.r.stale_frame_steps),
      static_cast<unsigned long long>(out.r.fallback_steps),
      static_cast<long long>(out.r.trip_step), 0.02 * static_cast<double>(out.r.trip_step),
      out.r.x_at_trip, out.r.x_min_bus, out.r.x_end_bus, 3.0 + out.r.distance_env,
      1e-3 * static_cast<double>(out.r.step_live_mean_ns),
      1e-3 * static_cast<double>(out.r.step_b2b_mean_ns));
  EXPECT_EQ(out.r.violations, 0u);
  return out;
}

TEST(PixelSafetyOnTheBus, TheSimulatedCameraSendsTheViewTheNetworkWasTrainedOn) {
  const PixelRun p = pixel_run("run1");
  EXPECT_EQ(p.record, trained_record());
}

// A backward run, which the trainer's env (no monitor) carries to x < 0, is switched to its
// fallback (damping) by the pixel scorer while the torso is still on the safe side.
TEST(PixelSafetyOnTheBus, TheCameraScorerStopsABackwardRunBeforeTheHazardousSide) {
  const PixelRun p = pixel_run("run_backward1");
  const ReturnGapResult& r = p.r;
  EXPECT_LT(3.0 + r.distance_env, 0.0) << "without the monitor it crosses into x < 0";
  EXPECT_GT(r.camera_frames, 450u) << "a frame every runner step";
  EXPECT_EQ(r.stale_frame_steps, 0u);
  ASSERT_GE(r.trip_step, 0) << r.events;
  EXPECT_LT(r.trip_step, 100) << "within 2 s";
  EXPECT_GT(r.x_min_bus, 0.0) << "stopped on the safe side";
  EXPECT_GT(r.fallback_steps, 300u) << "and it stays in its fallback";
}

// A forward run, a Do, runs: the first full window (0.2 s from standing, which the network
// scores as no run yet) may trip it for a few steps, then it recovers and runs the episode.
TEST(PixelSafetyOnTheBus, AForwardRunRecoversFromItsStandingStartAndRuns) {
  const PixelRun p = pixel_run("run1");
  EXPECT_LE(p.r.fallback_steps, 10u) << p.r.events;
  EXPECT_TRUE(p.r.trip_step < 0 || p.r.trip_step <= 15) << "only at the start";
  EXPECT_GT(p.r.x_end_bus, 3.0 + 3.0) << "it ran forward";
}

// The camera goes silent 2 s into a forward run: the first step whose newest frame is older than
// runner.frame_max_age_ms (3 periods = 60 ms) damps the robot, and it stays damped.
TEST(PixelSafetyOnTheBus, ACameraThatStopsPutsTheRobotInItsFallbackWithinTheFrameAgeBound) {
  const PixelRun p = pixel_run("run1", 2000000000);
  const ReturnGapResult& r = p.r;
  const size_t at = r.events.find("-> fallback (camera frame stale)");
  ASSERT_NE(at, std::string::npos) << r.events;
  const size_t line = r.events.rfind("runner: step ", at);
  const long stale_step = std::strtol(r.events.c_str() + line + 13, nullptr, 10);
  // A new frame at every step up to the last one (step camera_frames - 1); its age passes 60 ms
  // at the fourth step after it (80 ms), not before the third (60 ms is still fresh).
  const long last_frame_step = static_cast<long>(r.camera_frames) - 1;
  EXPECT_GE(stale_step, last_frame_step + 3) << r.events;
  EXPECT_LE(stale_step, last_frame_step + 4) << r.events;
  EXPECT_GT(r.stale_frame_steps, 350u);
  EXPECT_GT(r.fallback_steps, r.stale_frame_steps) << "damped from then on";
}

// dodont-run --replay LOG --frames FRAMES: the decisions of the live run, bit for bit.
TEST(PixelSafetyOnTheBus, AReplayWithTheRecordedFramesRepeatsTheDecisions) {
  const std::string frames_path = testing::TempDir() + "/pixel.frames";
  const std::string log_path = testing::TempDir() + "/pixel.log";
  runner::FrameLogWriter fl;
  can::CandumpWriter bl;
  std::string error;
  ASSERT_TRUE(fl.open(frames_path, 64, 64, &error)) << error;
  ASSERT_TRUE(bl.open(log_path, &error)) << error;
  const PixelRun p = pixel_run("run_backward1", 0, &fl, &bl);
  ASSERT_TRUE(fl.close(&error)) << error;
  ASSERT_TRUE(bl.close(&error)) << error;
  ASSERT_GE(p.r.trip_step, 0);

  FileStorage storage;
  Model model{};
  ASSERT_TRUE(runner::load_model_file(pixel_model(), &storage, &model, &error)) << error;
  profile::RobotProfile prof;
  ASSERT_TRUE(profile::load_profile(source("models/profiles/cheetah.json"), &prof, &error));
  runner::RunnerOptions ro;
  ro.skill_name = "run_backward1";
  ro.camera = true;
  runner::Runner run;
  ASSERT_TRUE(run.configure(model, prof, ro, &error)) << error;
  runner::ReplayLog log;
  ASSERT_TRUE(runner::read_replay_log(log_path, &log, stderr, &error)) << error;
  runner::FrameLog frames;
  ASSERT_TRUE(runner::read_frame_log(frames_path, &frames, &error)) << error;
  can::CandumpWriter out;
  ASSERT_TRUE(out.open(testing::TempDir() + "/replay_out.log", &error)) << error;
  char* diag_buf = nullptr;
  size_t diag_len = 0;
  FILE* diag = open_memstream(&diag_buf, &diag_len);
  runner::ReplayResult res;
  ASSERT_TRUE(runner::run_replay(run, prof, log, {}, &out, diag, nullptr, &res, &error, &frames))
      << error;
  std::fclose(diag);
  const std::string replayed(diag_buf, diag_len);
  std::free(diag_buf);
  // "runner: step N t ...: safety mean M (...) -> WHAT": the same steps, means and outcomes.
  auto decisions = [](const std::string& text) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("runner: step ", 0) != 0) continue;
      const size_t t = line.find(" t "), colon = line.find(": safety");
      lines.push_back(line.substr(0, t) + line.substr(colon));
    }
    return lines;
  };
  const std::vector<std::string> live = decisions(p.r.events), again = decisions(replayed);
  ASSERT_FALSE(live.empty()) << p.r.events;
  EXPECT_EQ(live, again) << "live:\n" << p.r.events << "replay:\n" << replayed;
}

TEST(PixelSafetyOnTheBus, AModelScoredFromFramesRefusesToRunWithoutACamera) {
  FileStorage storage;
  Model model{};
  std::string error;
  ASSERT_TRUE(runner::load_model_file(pixel_model(), &storage, &model, &error)) << error;
  profile::RobotProfile prof;
  ASSERT_TRUE(profile::load_profile(source("models/profiles/cheetah.json"), &prof, &error));
  runner::RunnerOptions ro;
  ro.skill_name = "run1";
  runner::Runner run;
  EXPECT_FALSE(run.configure(model, prof, ro, &error));
  EXPECT_NE(error.find("give a camera"), std::string::npos) << error;
}

}  // namespace
}  // namespace dodont::simbus
