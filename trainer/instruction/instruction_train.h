// Training DoDont's instruction network on Do (y = 1) and Don't (y = 0) frame pairs: random shift,
// BCE on p̂ = (tanh + 1) / 2, Adam, class-balanced batches, validation on held-out videos.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "instruction/instruction_net.h"
#include "video/pair_dataset.h"

namespace dodont::instruction {

struct EpochReport {
  int epoch = 0;  // 1-based
  int steps = 0;  // gradient steps in this epoch
  double train_loss = 0;
  double train_accuracy = 0;    // on the augmented training batches
  double val_loss = 0;          // NaN without held-out videos
  double val_accuracy = 0;      // at p̂ >= 0.5; NaN without held-out videos
  double val_auc = 0;           // NaN without held-out videos of both classes
  double pairs_per_second = 0;  // training pairs through forward + backward + Adam, incl. shift
  double seconds = 0;
};

struct TrainSummary {
  size_t train_videos = 0, val_videos = 0, train_pairs = 0, val_pairs = 0;
  std::vector<EpochReport> epochs;
};

// Trains a fresh network (training form, see make_instruction_net) and returns it. Each epoch has
// ceil(max(train_pairs, epoch_pairs) / batch) steps; each batch draws half its pairs from Do and
// half from Don't (uniformly, with replacement), so class imbalance in the videos does not bias p̂.
// Throws std::invalid_argument when the training videos lack a class. on_epoch sees each epoch's
// report; on_progress gets a line about every 10 s within long epochs.
nn::Sequential train_instruction(const video::PairDataset& data, const video::VideoSplit& split,
                                 const InstructionConfig& c, TrainSummary* summary,
                                 const std::function<void(const EpochReport&)>& on_epoch = {},
                                 const std::function<void(const std::string&)>& on_progress = {});

// p̂ of pairs without augmentation, for a network of either form (training: (tanh + 1) / 2;
// deploy: the sigmoid output as is), in chunks of `chunk` columns.
std::vector<float> predict_pairs(nn::Sequential& net, bool training_form,
                                 const video::PairDataset& data,
                                 const std::vector<video::FramePair>& pairs, int chunk = 256);

}  // namespace dodont::instruction
