// The instruction network's training loop (DoDont §4): shifted frame pairs, BCE, Adam.
#include "instruction/instruction_train.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "instruction/metrics.h"
#include "nn/adam.h"
#include "nn/losses.h"
#include "nn/matmul.h"

namespace dodont::instruction {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Mean BCE of probabilities against labels (the validation loss; same clamp as nn::bce_loss).
double mean_bce(const std::vector<float>& p, const std::vector<float>& y) {
  double sum = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const double lp = std::max(std::log(static_cast<double>(p[i])), -100.0);
    const double lq = std::max(std::log(1.0 - static_cast<double>(p[i])), -100.0);
    sum -= y[i] * lp + (1.0 - y[i]) * lq;
  }
  return p.empty() ? std::nan("") : sum / static_cast<double>(p.size());
}

}  // namespace

std::vector<float> predict_pairs(nn::Sequential& net, bool training_form,
                                 const video::PairDataset& data,
                                 const std::vector<video::FramePair>& pairs, int chunk) {
  const int h = data.height(), w = data.width();
  const nn::Index features = static_cast<nn::Index>(h) * w * 6;
  nn::Matrix x(features, chunk);
  std::vector<float> out;
  out.reserve(pairs.size());
  for (size_t b0 = 0; b0 < pairs.size(); b0 += static_cast<size_t>(chunk)) {
    const nn::Index n = static_cast<nn::Index>(std::min(pairs.size() - b0, size_t(chunk)));
    for (nn::Index j = 0; j < n; ++j) {
      const video::FramePair& p = pairs[b0 + static_cast<size_t>(j)];
      const video::Video& v = data.video(p.video);
      video::stack_pair(v.frame(p.frame), v.frame(p.frame + 1), h, w, 0, 0, x.col(j).data());
    }
    const nn::ConstView y = net.forward(x.leftCols(n));
    for (nn::Index j = 0; j < n; ++j) {
      out.push_back(training_form ? (y(0, j) + 1.0f) * 0.5f : y(0, j));
    }
  }
  return out;
}

nn::Sequential train_instruction(const video::PairDataset& data, const video::VideoSplit& split,
                                 const InstructionConfig& c, TrainSummary* summary,
                                 const std::function<void(const EpochReport&)>& on_epoch,
                                 const std::function<void(const std::string&)>& on_progress) {
  nn::set_num_threads(c.threads);
  nn::Rng rng(c.seed);
  nn::Sequential net = make_instruction_net(c, rng);
  nn::AdamConfig adam_config;
  adam_config.lr = c.lr;
  nn::Adam adam(net.params(), adam_config);

  // Training pairs by class: balanced batches draw from each list.
  const std::vector<video::FramePair> train_pairs = data.pairs(split.train);
  const std::vector<video::FramePair> val_pairs = data.pairs(split.validation);
  std::vector<video::FramePair> by_class[2];
  for (const video::FramePair& p : train_pairs) by_class[data.label(p) >= 0.5f].push_back(p);
  if (by_class[0].empty() || by_class[1].empty()) {
    throw std::invalid_argument("training needs frame pairs of both Do and Don't videos (have " +
                                std::to_string(by_class[1].size()) + " Do, " +
                                std::to_string(by_class[0].size()) + " Don't)");
  }
  std::vector<float> val_labels;
  for (const video::FramePair& p : val_pairs) val_labels.push_back(data.label(p));
  *summary = TrainSummary{};
  summary->train_videos = split.train.size();
  summary->val_videos = split.validation.size();
  summary->train_pairs = train_pairs.size();
  summary->val_pairs = val_pairs.size();

  const int h = c.height, w = c.width;
  if (data.height() != h || data.width() != w) {
    throw std::invalid_argument("dataset frames are " + std::to_string(data.width()) + "x" +
                                std::to_string(data.height()) + ", the network takes " +
                                std::to_string(w) + "x" + std::to_string(h));
  }
  const nn::Index B = c.batch;
  nn::Matrix x(static_cast<nn::Index>(h) * w * 6, B);
  nn::Matrix labels(1, B), p(1, B), dp(1, B);
  const size_t epoch_pairs = std::max(train_pairs.size(), static_cast<size_t>(c.epoch_pairs));
  const int steps = std::max<int>(1, static_cast<int>((epoch_pairs + B - 1) / B));
  const uint64_t span = static_cast<uint64_t>(2 * c.shift_pad + 1);

  for (int epoch = 1; epoch <= c.epochs; ++epoch) {
    const Clock::time_point t0 = Clock::now();
    Clock::time_point last_note = t0;
    double loss_sum = 0, right = 0;
    for (int step = 0; step < steps; ++step) {
      // ---- batch: half Do, half Don't, each pair shifted by its own random offset ----
      for (nn::Index j = 0; j < B; ++j) {
        const int cls = j < B / 2 ? 1 : 0;
        const std::vector<video::FramePair>& pool = by_class[cls];
        const video::FramePair& pr = pool[rng.below(pool.size())];
        const video::Video& v = data.video(pr.video);
        const int dy = static_cast<int>(rng.below(span)) - c.shift_pad;
        const int dx = static_cast<int>(rng.below(span)) - c.shift_pad;
        video::stack_pair(v.frame(pr.frame), v.frame(pr.frame + 1), h, w, dy, dx, x.col(j).data());
        labels(0, j) = static_cast<float>(cls);
      }
      // ---- p̂ = (tanh(f(x)) + 1) / 2, BCE, dL/dtanh = dL/dp̂ / 2 ----
      const nn::ConstView y = net.forward(x);
      p = (y.array() + 1.0f) * 0.5f;
      loss_sum += nn::bce_loss(p, labels, dp);
      for (nn::Index j = 0; j < B; ++j) right += (p(0, j) >= 0.5f) == (labels(0, j) >= 0.5f);
      dp *= 0.5f;
      adam.zero_grad();
      net.backward(dp, /*need_input_grad=*/false);
      adam.step();
      if (on_progress && std::chrono::duration<double>(Clock::now() - last_note).count() > 10.0) {
        last_note = Clock::now();
        on_progress("epoch " + std::to_string(epoch) + " step " + std::to_string(step + 1) + "/" +
                    std::to_string(steps));
      }
    }
    EpochReport r;
    r.epoch = epoch;
    r.steps = steps;
    r.seconds = seconds_since(t0);
    r.pairs_per_second = static_cast<double>(steps) * static_cast<double>(B) / r.seconds;
    r.train_loss = loss_sum / steps;
    r.train_accuracy = right / (static_cast<double>(steps) * static_cast<double>(B));
    if (!val_pairs.empty()) {
      const std::vector<float> scores = predict_pairs(net, true, data, val_pairs);
      r.val_loss = mean_bce(scores, val_labels);
      r.val_accuracy = accuracy(scores, val_labels);
      r.val_auc = roc_auc(scores, val_labels);
    } else {
      r.val_loss = r.val_accuracy = r.val_auc = std::nan("");
    }
    summary->epochs.push_back(r);
    if (on_epoch) on_epoch(r);
  }
  return net;
}

}  // namespace dodont::instruction
