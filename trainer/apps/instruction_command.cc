// `dodont-train instruction` (train p̂ψ on Do / Don't videos) and `dodont-train distill` (the state
// scorer from p̂ψ on rendered replay trajectories, or from Do / Don't state trajectories).
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "apps/commands.h"
#include "dodont/model_writer.h"
#include "envs/env.h"
#include "envs/host_layout.h"
#include "instruction/calibration_pairs.h"
#include "instruction/camera_record.h"
#include "instruction/distill.h"
#include "instruction/instruction_train.h"
#include "instruction/metrics.h"
#include "video/video_io.h"

namespace {

using namespace dodont;

// One error line, then a non-zero exit (the CLI contract).
[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "dodont-train: %s\n", what.c_str());
  std::exit(1);
}

// A checkpoint for a scorer (instruction network or safety graph): Do at p >= 0.5.
ModelWriter scorer_checkpoint(const std::string& producer) {
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", producer);
  w.set_f32("dodont.safety_threshold", 0.5f);
  return w;
}

void write_checkpoint(ModelWriter& w, const std::string& out) {
  std::vector<uint8_t> bytes;
  std::string error;
  if (!w.finish(&bytes, &error)) fail(out + ": " + error);
  if (!write_file_atomic(out, bytes, &error)) fail(error);
}

struct InstructionArgs {
  std::vector<std::string> dos, donts, val_dos, val_donts;
  std::string out, metrics, env, calib_out;
  instruction::InstructionConfig config;
};

// The exporter's calibration rows for the instruction graph: 800 fix the ranges, 200 (every
// fifth) are the report's held-out pairs; 1000 pairs of 64x64x6 floats are 98 MB.
constexpr uint32_t kCalibrationRows = 1000;
// The state scorer's rows are small ([s, s']): 4000, of which 800 are the report's.
constexpr uint32_t kTransitionCalibrationRows = 4000;

// An output's folder must exist before hours of training are spent on it.
void check_output_folder(const std::string& path, const char* flag) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    fail(std::string(flag) + " " + path + ": folder " + parent.string() + " does not exist");
}

void run_instruction(const InstructionArgs& a) {
  const instruction::InstructionConfig& c = a.config;
  check_output_folder(a.out, "--out");
  if (!a.calib_out.empty()) check_output_folder(a.calib_out, "--calib-out");
  // The camera --env declares: dodont-render's default view of that robot at the network's size.
  std::optional<instruction::CameraRecord> declared;
  if (!a.env.empty()) {
    const auto robot = envs::robot_from_name(a.env);
    if (!robot) fail("--env: unknown robot '" + a.env + "' (cheetah, quadruped, point_mass)");
    try {
      render::RenderConfig rc;
      rc.height = c.height;
      rc.width = c.width;
      const char* name = envs::robot_spec(*robot).name;
      rc.camera = render::default_camera(name);
      declared = instruction::camera_record(envs::load_robot(*robot)->mj(), name, rc);
    } catch (const std::exception& e) {
      fail(e.what());
    }
  }
  // Read every video first: a bad file stops the run before any training. Every video's camera
  // (its .camera.json from dodont-render) must be the same view at the network's size.
  video::PairDataset data;
  size_t counts[2] = {0, 0}, without_camera = 0;
  std::optional<instruction::CameraRecord> camera = declared;
  std::string camera_source = "--env " + a.env;
  // Separately rendered validation videos (--val-do / --val-dont): every given Do and Don't
  // video trains, as the paper's four of each do; otherwise whole videos are held out.
  const bool separate_validation = !a.val_dos.empty() || !a.val_donts.empty();
  if (separate_validation && (a.val_dos.empty() || a.val_donts.empty()))
    fail("--val-do and --val-dont: give both (held-out videos of each class)");
  std::vector<size_t> validation_videos;
  bool floor_seen = false;
  try {
    for (const auto& [inputs, label, held_out] :
         {std::tuple{&a.dos, 1.0f, false}, std::tuple{&a.donts, 0.0f, false},
          std::tuple{&a.val_dos, 1.0f, true}, std::tuple{&a.val_donts, 0.0f, true}}) {
      for (const auto& path : video::expand_video_paths(*inputs)) {
        if (held_out) validation_videos.push_back(data.videos());
        data.add(video::read_video(path, c.height, c.width), label);
        if (!held_out) ++counts[label > 0.5f];
        const std::optional<instruction::CameraRecord> r = instruction::read_camera_sidecar(path);
        if (!r) {
          ++without_camera;
          continue;
        }
        const std::string sidecar = instruction::camera_sidecar_path(path).string();
        if (r->width != c.width || r->height != c.height) {
          fail(sidecar + ": the video was rendered at " + std::to_string(r->width) + "x" +
               std::to_string(r->height) + ", the network takes " + std::to_string(c.width) + "x" +
               std::to_string(c.height) +
               " and the scorer renders at that size (render the videos with --size " +
               std::to_string(c.width) + ")");
        }
        if (!camera) {
          camera = r;
          camera_source = sidecar;
        } else if (!floor_seen) {
          camera->floor = r->floor;  // --env names the robot's camera; the floor is the videos'
        }
        floor_seen = true;
        if (camera_source != sidecar) {
          if (const std::string diff = instruction::camera_mismatch(*camera, *r); !diff.empty()) {
            fail(sidecar + ": filmed with " + instruction::describe(*r) + ", but " + camera_source +
                 " says " + instruction::describe(*camera) + " (" + diff + ")");
          }
        }
      }
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
  if (camera) {
    std::fprintf(stderr, "instruction: videos of %s%s\n", instruction::describe(*camera).c_str(),
                 without_camera > 0 ? " (some videos have no .camera.json)" : "");
  } else {
    std::fprintf(stderr,
                 "instruction: the videos have no .camera.json and no --env was given: the "
                 "checkpoint records no camera and cannot score rendered transitions\n");
  }
  video::VideoSplit split;
  if (separate_validation) {
    split.validation = validation_videos;
    for (size_t i = 0; i < validation_videos.front(); ++i) split.train.push_back(i);
  } else {
    split = video::split_by_video(data, c.val_fraction, c.seed);
  }
  std::fprintf(stderr,
               "instruction: %zu Do and %zu Don't videos, %zu train / %zu held-out videos; "
               "batch %d, lr %g, %d epochs of >= %d pairs, %d thread(s)\n",
               counts[1], counts[0], split.train.size(), split.validation.size(), c.batch, c.lr,
               c.epochs, c.epoch_pairs, c.threads);
  std::FILE* metrics = nullptr;
  if (!a.metrics.empty()) {
    metrics = std::fopen(a.metrics.c_str(), "w");
    if (metrics == nullptr) fail(a.metrics + ": cannot open for writing");
  }
  instruction::TrainSummary summary;
  nn::Sequential net;
  try {
    net = instruction::train_instruction(
        data, split, c, &summary,
        [&](const instruction::EpochReport& r) {
          std::fprintf(stderr,
                       "epoch %d/%d  loss %.4f  train_acc %.3f  val_loss %.4f  val_acc %.3f  "
                       "val_auc %.3f  %.0f pairs/s  %.1f s\n",
                       r.epoch, c.epochs, r.train_loss, r.train_accuracy, r.val_loss,
                       r.val_accuracy, r.val_auc, r.pairs_per_second, r.seconds);
          if (metrics != nullptr) {
            std::fprintf(metrics,
                         "{\"epoch\": %d, \"train_loss\": %.6f, \"train_accuracy\": %.6f, "
                         "\"val_loss\": %.6f, \"val_accuracy\": %.6f, \"val_auc\": %.6f, "
                         "\"pairs_per_second\": %.1f}\n",
                         r.epoch, r.train_loss, r.train_accuracy,
                         std::isnan(r.val_loss) ? -1 : r.val_loss,
                         std::isnan(r.val_accuracy) ? -1 : r.val_accuracy,
                         std::isnan(r.val_auc) ? -1 : r.val_auc, r.pairs_per_second);
            std::fflush(metrics);
          }
        },
        [](const std::string& line) { std::fprintf(stderr, "  %s\n", line.c_str()); });
  } catch (const std::exception& e) {
    fail(e.what());
  }
  if (metrics != nullptr) std::fclose(metrics);

  ModelWriter w = scorer_checkpoint("dodont-train instruction");
  std::string error;
  if (!instruction::add_instruction_graph(w, instruction::to_deploy_form(net), c.height, c.width,
                                          camera ? &*camera : nullptr, &error)) {
    fail(error);
  }
  if (!summary.epochs.empty()) {
    const auto& last = summary.epochs.back();
    w.set_f64("instruction.val_accuracy", last.val_accuracy);
    w.set_f64("instruction.val_auc", last.val_auc);
  }
  w.set_u32("instruction.train_videos", static_cast<uint32_t>(summary.train_videos));
  w.set_u32("instruction.val_videos", static_cast<uint32_t>(summary.val_videos));
  write_checkpoint(w, a.out);
  std::fprintf(stderr, "instruction: wrote %s (graph 'instruction')\n", a.out.c_str());
  if (!a.calib_out.empty()) {
    instruction::CalibrationPairs pairs;
    try {
      pairs = instruction::draw_calibration_pairs(data, split, c, kCalibrationRows);
    } catch (const std::exception& e) {
      fail(e.what());
    }
    if (!instruction::write_calibration_pairs(a.calib_out, "instruction", pairs,
                                              "dodont-train instruction", &error)) {
      fail(error);
    }
    std::fprintf(stderr,
                 "instruction: wrote %s (%u calibration pairs; every fifth, the exporter's report "
                 "rows, %s)\n",
                 a.calib_out.c_str(), pairs.rows,
                 pairs.report_rows_held_out
                     ? "from the held-out videos"
                     : "from the training videos: no held-out videos of both classes");
  }
}

struct DistillArgs {
  std::string instruction, out, env, calib_out;
  std::vector<std::string> data, dos, donts;
  instruction::StateScorerConfig config;
};

void run_distill(const DistillArgs& a) {
  check_output_folder(a.out, "--out");
  if (!a.calib_out.empty()) check_output_folder(a.calib_out, "--calib-out");
  const bool from_teacher = !a.instruction.empty();
  if (from_teacher == (!a.dos.empty() || !a.donts.empty())) {
    fail("give either --instruction CKPT --data REPLAY... or --do CSV... --dont CSV...");
  }
  if (from_teacher && a.data.empty()) fail("--instruction needs --data (trajectory CSVs)");
  if (!from_teacher && (a.dos.empty() || a.donts.empty())) fail("--do and --dont both needed");
  instruction::TransitionSet set;
  try {
    if (from_teacher) {
      const auto robot = envs::robot_from_name(a.env);
      if (!robot) fail("--env: unknown robot '" + a.env + "'");
      auto model = envs::load_robot(*robot);
      envs::Env env(model);
      instruction::PixelScorer scorer(model->mj(), a.env, a.instruction);
      size_t id = 0;
      double mean = 0;
      for (const auto& path : instruction::expand_csv_paths(a.data)) {
        const instruction::Trajectory t = instruction::read_trajectory_csv(path);
        std::vector<float> p;
        try {
          p = instruction::teacher_scores(model->mj(), env.mj_data(), scorer, t);
        } catch (const std::exception& e) {
          fail(path + ": " + e.what());
        }
        for (const float v : p) mean += v;
        set.add(t, p, id++);
      }
      std::fprintf(stderr, "distill: %zu transitions of %zu trajectories, mean p_hat %.3f\n",
                   set.size(), id, mean / static_cast<double>(std::max<size_t>(1, set.size())));
    } else {
      // Held-out trajectories are chosen per class (held_out_trajectories).
      const auto dos = instruction::expand_csv_paths(a.dos);
      const auto donts = instruction::expand_csv_paths(a.donts);
      size_t id = 0;
      for (size_t i = 0; i < std::max(dos.size(), donts.size()); ++i) {
        for (const auto& [list, label] : {std::pair{&dos, 1.0f}, std::pair{&donts, 0.0f}}) {
          if (i >= list->size()) continue;
          const instruction::Trajectory t = instruction::read_trajectory_csv((*list)[i]);
          set.add(t, std::vector<float>(t.rows() - 1, label), id++);
        }
      }
      std::fprintf(stderr, "distill: %zu labelled transitions of %zu trajectories\n", set.size(),
                   id);
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
  std::vector<instruction::StateScorerEpoch> epochs;
  nn::Sequential net;
  try {
    net = instruction::train_state_scorer(
        set, a.config, &epochs, [&](const instruction::StateScorerEpoch& r) {
          std::fprintf(
              stderr, "epoch %d/%d  loss %.4f  val_agreement %.3f  val_mae %.3f  val_auc %.3f\n",
              r.epoch, a.config.epochs, r.train_loss, r.val_agreement, r.val_mae, r.val_auc);
        });
  } catch (const std::exception& e) {
    fail(e.what());
  }
  ModelWriter w = scorer_checkpoint(from_teacher ? "dodont-train distill (from instruction)"
                                                 : "dodont-train distill (from Do/Don't states)");
  if (!epochs.empty()) w.set_f64("safety.val_agreement", epochs.back().val_agreement);
  std::string error;
  if (!instruction::add_safety_graph(w, net, set.obs_dim, &error)) fail(error);
  write_checkpoint(w, a.out);
  std::fprintf(stderr, "distill: wrote %s (graph 'safety')\n", a.out.c_str());
  if (!a.calib_out.empty()) {
    instruction::CalibrationPairs rows;
    try {
      rows = instruction::draw_calibration_transitions(
          set, instruction::held_out_trajectories(set, a.config.val_fraction), a.config.seed,
          kTransitionCalibrationRows);
    } catch (const std::exception& e) {
      fail(e.what());
    }
    if (!instruction::write_calibration_pairs(a.calib_out, "safety", rows, "dodont-train distill",
                                              &error)) {
      fail(error);
    }
    std::fprintf(stderr,
                 "distill: wrote %s (%u calibration transitions; every fifth, the exporter's "
                 "report rows, %s)\n",
                 a.calib_out.c_str(), rows.rows,
                 rows.report_rows_held_out
                     ? "from the held-out trajectories"
                     : "from the training trajectories: no held-out ones of both classes");
  }
}

// The oracle in place of p_hat (DoDont paper §5.3.2's "METRA with a hand-written safe-side
// function"): p = sigmoid(gain (x' - boundary)) on the safe side's sign, x' the torso's x after
// the transition, as graph 'safety' on [s, s'] like a distilled scorer.
struct OracleArgs {
  std::string env = "cheetah", hazard_side = "left", out;
  double gain = 20.0;
};

void run_oracle(const OracleArgs& a) {
  const auto robot = envs::robot_from_name(a.env == "point" ? "point_mass" : a.env);
  if (!robot) fail("--env: unknown robot '" + a.env + "'");
  if (a.hazard_side != "left" && a.hazard_side != "right") fail("--hazard-side: left or right");
  const envs::HostLayout layout = envs::host_layout(*envs::load_robot(*robot));
  const int obs_dim = static_cast<int>(layout.observation.size());
  int x = -1;
  nn::Sequential net;
  try {
    net = instruction::oracle_scorer(layout.observation, a.hazard_side == "left", a.gain, &x);
  } catch (const std::exception& e) {
    fail("--env " + a.env + ": " + e.what());
  }
  ModelWriter w = scorer_checkpoint("dodont-train oracle (hazardous side " + a.hazard_side + ")");
  std::string error;
  if (!instruction::add_safety_graph(w, net, obs_dim, &error)) fail(error);
  write_checkpoint(w, a.out);
  std::fprintf(stderr, "oracle: wrote %s (graph 'safety', p = sigmoid(%s%g x'), x' = s'[%d] %s)\n",
               a.out.c_str(), a.hazard_side == "left" ? "" : "-", a.gain, x,
               layout.observation[static_cast<size_t>(x)].c_str());
}

}  // namespace

namespace dodont::apps {

void register_instruction_command(CLI::App& app) {
  auto args = std::make_shared<InstructionArgs>();
  CLI::App* cmd = app.add_subcommand(
      "instruction",
      "Train DoDont's instruction network p_hat(s, s') on Do and Don't videos.\n"
      "Examples:\n"
      "  dodont-train instruction --do runs/ --dont rolls/ --out instruction.ddnt\n"
      "  dodont-train instruction --do r1.mp4 r2.mp4 --dont f1.mkv --epochs 50 --batch 256 \\\n"
      "      --out instruction.ddnt --metrics instruction.jsonl\n"
      "  dodont-train instruction --do right/ --dont left/ --threads 2 --out pm.ddnt\n"
      "  dodont-train instruction --do right/ --dont left/ --out pm.ddnt --calib-out pm.calib\n"
      "  dodont-export quantize pm.ddnt --calib pm.calib -o instruction.ddnt --report r.json");
  auto& c = args->config;
  cmd->add_option("--do", args->dos, "Do videos (files or directories of .mp4/.avi/.mkv/...)")
      ->required();
  cmd->add_option("--dont", args->donts, "Don't videos (files or directories)")->required();
  cmd->add_option("--out", args->out, "checkpoint to write (graph 'instruction'; atomic)")
      ->required();
  cmd->add_option("--metrics", args->metrics, "JSON lines, one per epoch");
  cmd->add_option("--calib-out", args->calib_out,
                  "calibration pairs for dodont-export quantize (training pairs shifted as in "
                  "training; every fifth pair, the export report's, from the held-out videos)");
  cmd->add_option("--env", args->env,
                  "robot whose dodont-render default camera filmed the videos (checked against "
                  "their .camera.json; needed to score rendered transitions when they have none)");
  cmd->add_option("--epochs", c.epochs, "epochs of max(training pairs, --epoch-pairs) pairs")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--epoch-pairs", c.epoch_pairs,
                  "pairs drawn per epoch at least (few videos give few pairs per pass)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--batch", c.batch, "pairs per step (paper: 1024)")
      ->capture_default_str()
      ->check(CLI::Range(2, 65536));
  cmd->add_option("--lr", c.lr, "Adam learning rate (paper: 1e-4)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--shift", c.shift_pad, "random shift in pixels")
      ->capture_default_str()
      ->check(CLI::Range(0, 16));
  CLI::Option* val_do = cmd->add_option(
      "--val-do", args->val_dos,
      "held-out Do videos for validation only (with --val-dont: every --do and --dont video "
      "trains)");
  CLI::Option* val_dont =
      cmd->add_option("--val-dont", args->val_donts, "held-out Don't videos for validation only");
  cmd->add_option("--val-fraction", c.val_fraction,
                  "share of each class's videos held out (without --val-do/--val-dont)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.9))
      ->excludes(val_do)
      ->excludes(val_dont);
  cmd->add_option("--seed", c.seed)->capture_default_str();
  cmd->add_option("--threads", c.threads)->capture_default_str()->check(CLI::Range(1, 2));
  cmd->callback([args] { run_instruction(*args); });
}

void register_distill_command(CLI::App& app) {
  auto args = std::make_shared<DistillArgs>();
  CLI::App* cmd = app.add_subcommand(
      "distill",
      "Train the state scorer (graph 'safety', an MLP on [s, s']) to match p_hat on rendered\n"
      "trajectories, or directly from Do / Don't state trajectories (CSV from dodont-render).\n"
      "Examples:\n"
      "  dodont-train distill --instruction instruction.ddnt --env cheetah --data replay/ \\\n"
      "      --out safety.ddnt\n"
      "  dodont-train distill --do right_csv/ --dont left_csv/ --out safety.ddnt\n"
      "  dodont-train distill --instruction pm.ddnt --env point_mass --data a.csv b.csv \\\n"
      "      --epochs 50 --out safety.ddnt");
  auto& c = args->config;
  cmd->add_option("--instruction", args->instruction, "instruction checkpoint (the teacher)");
  cmd->add_option("--env", args->env, "robot of the trajectories (with --instruction)")
      ->default_val("cheetah");
  cmd->add_option("--data", args->data, "trajectory CSVs or directories (replay to re-render)");
  cmd->add_option("--do", args->dos, "Do trajectory CSVs or directories");
  cmd->add_option("--dont", args->donts, "Don't trajectory CSVs or directories");
  cmd->add_option("--out", args->out, "checkpoint to write (graph 'safety'; atomic)")->required();
  cmd->add_option("--calib-out", args->calib_out,
                  "calibration rows [s, s'] for dodont-export quantize, labelled at p = 0.5 "
                  "(every fifth, the export report's, from the held-out trajectories)");
  cmd->add_option("--epochs", c.epochs)->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--batch", c.batch)->capture_default_str()->check(CLI::Range(2, 65536));
  cmd->add_option("--lr", c.lr)->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--val-fraction", c.val_fraction)
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.9));
  cmd->add_option("--seed", c.seed)->capture_default_str();
  cmd->callback([args] { run_distill(*args); });
}

void register_oracle_command(CLI::App& app) {
  auto args = std::make_shared<OracleArgs>();
  CLI::App* cmd = app.add_subcommand(
      "oracle",
      "Write the oracle safety scorer: graph 'safety' on [s, s'], p = sigmoid(gain x') on the\n"
      "safe side of x = 0, for `dodont-train skills --instruction` in place of a distilled\n"
      "scorer (the paper's METRA with a hand-written safe-side function). Example:\n"
      "  dodont-train oracle --env cheetah --hazard-side left --out oracle.dodont");
  cmd->add_option("--env", args->env, "cheetah | quadruped | point")->capture_default_str();
  cmd->add_option("--hazard-side", args->hazard_side, "left (x < 0) or right")
      ->capture_default_str();
  cmd->add_option("--gain", args->gain, "per metre")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--out", args->out, "checkpoint to write (graph 'safety'; atomic)")->required();
  cmd->callback([args] { run_oracle(*args); });
}

}  // namespace dodont::apps
