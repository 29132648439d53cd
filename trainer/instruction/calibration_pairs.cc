// Drawing and writing the instruction network's calibration rows (see calibration_pairs.h).
#include "instruction/calibration_pairs.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "nn/rng.h"

namespace dodont::instruction {

namespace {

// Pairs of each class among the given videos: [0] Don't, [1] Do.
void pairs_by_class(const video::PairDataset& data, const std::vector<size_t>& videos,
                    std::vector<video::FramePair> out[2]) {
  for (const video::FramePair& p : data.pairs(videos)) out[data.label(p) >= 0.5f].push_back(p);
}

}  // namespace

CalibrationPairs draw_calibration_pairs(const video::PairDataset& data,
                                        const video::VideoSplit& split, const InstructionConfig& c,
                                        uint32_t rows) {
  std::vector<video::FramePair> train[2], held[2];
  pairs_by_class(data, split.train, train);
  pairs_by_class(data, split.validation, held);
  if (train[0].empty() || train[1].empty()) {
    throw std::invalid_argument("calibration needs frame pairs of both Do and Don't videos");
  }
  CalibrationPairs out;
  out.report_rows_held_out = !held[0].empty() && !held[1].empty();
  const int h = data.height(), w = data.width();
  out.rows = rows;
  out.elements = static_cast<uint32_t>(h) * static_cast<uint32_t>(w) * 6;
  out.inputs.resize(uint64_t{rows} * out.elements);
  out.labels.resize(rows);
  nn::Rng rng(c.seed + 1);
  const uint64_t span = static_cast<uint64_t>(2 * c.shift_pad + 1);
  uint32_t report_rows = 0;
  for (uint32_t r = 0; r < rows; ++r) {
    const bool report_row = r % 5 == 4;
    // Do and Don't alternate within each kind of row, so both sets are balanced.
    const int cls = report_row ? static_cast<int>(report_rows++ % 2) : static_cast<int>(r % 2);
    const std::vector<video::FramePair>& pool =
        report_row && out.report_rows_held_out ? held[cls] : train[cls];
    const video::FramePair& p = pool[rng.below(pool.size())];
    int dy = 0, dx = 0;
    if (!report_row) {
      dy = static_cast<int>(rng.below(span)) - c.shift_pad;
      dx = static_cast<int>(rng.below(span)) - c.shift_pad;
    }
    const video::Video& v = data.video(p.video);
    video::stack_pair(v.frame(p.frame), v.frame(p.frame + 1), h, w, dy, dx,
                      out.inputs.data() + uint64_t{r} * out.elements);
    out.labels[r] = static_cast<float>(cls);
  }
  return out;
}

CalibrationPairs draw_calibration_transitions(const TransitionSet& data,
                                              const std::vector<bool>& held_out, uint64_t seed,
                                              uint32_t rows) {
  std::vector<size_t> train[2], held[2];  // transition indices by class
  for (size_t t = 0; t < data.size(); ++t) {
    (held_out[data.trajectory[t]] ? held : train)[data.target[t] >= 0.5f].push_back(t);
  }
  if (train[0].empty() || train[1].empty()) {
    throw std::invalid_argument("calibration needs transitions of both classes");
  }
  CalibrationPairs out;
  out.report_rows_held_out = !held[0].empty() && !held[1].empty();
  out.rows = rows;
  out.elements = static_cast<uint32_t>(2 * data.obs_dim);
  out.inputs.resize(uint64_t{rows} * out.elements);
  out.labels.resize(rows);
  nn::Rng rng(seed + 1);
  uint32_t report_rows = 0;
  for (uint32_t r = 0; r < rows; ++r) {
    const bool report_row = r % 5 == 4;
    const int cls = report_row ? static_cast<int>(report_rows++ % 2) : static_cast<int>(r % 2);
    const std::vector<size_t>& pool =
        report_row && out.report_rows_held_out ? held[cls] : train[cls];
    const size_t t = pool[rng.below(pool.size())];
    std::copy_n(data.x.begin() + static_cast<std::ptrdiff_t>(t * out.elements), out.elements,
                out.inputs.begin() + static_cast<std::ptrdiff_t>(uint64_t{r} * out.elements));
    out.labels[r] = static_cast<float>(cls);
  }
  return out;
}

bool write_calibration_pairs(const std::string& path, const std::string& graph,
                             const CalibrationPairs& pairs, const std::string& producer,
                             std::string* error) {
  ModelWriter w;
  w.set_string("dodont.kind", "calibration");
  w.set_string("dodont.producer", producer);
  w.add_tensor("calib/" + graph + "/in0", format::DType::kF32, {pairs.rows, pairs.elements},
               pairs.inputs.data());
  w.add_tensor("calib/" + graph + "/label", format::DType::kF32, {pairs.rows, 1},
               pairs.labels.data());
  std::vector<uint8_t> bytes;
  if (!w.finish(&bytes, error)) return false;
  return write_file_atomic(path, bytes, error);
}

}  // namespace dodont::instruction
