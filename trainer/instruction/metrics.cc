// Accuracy and rank-based ROC AUC.
#include "instruction/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace dodont::instruction {

double accuracy(const std::vector<float>& scores, const std::vector<float>& labels,
                double threshold) {
  if (scores.empty()) return std::nan("");
  size_t right = 0;
  for (size_t i = 0; i < scores.size(); ++i) {
    right += (scores[i] >= threshold) == (labels[i] >= 0.5f);
  }
  return static_cast<double>(right) / static_cast<double>(scores.size());
}

double roc_auc(const std::vector<float>& scores, const std::vector<float>& labels) {
  const size_t n = scores.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scores[a] < scores[b]; });
  // Average ranks (1-based) over runs of equal scores.
  double pos_rank_sum = 0;
  size_t n_pos = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && scores[order[j]] == scores[order[i]]) ++j;
    const double rank = (static_cast<double>(i + 1) + static_cast<double>(j)) / 2.0;
    for (size_t k = i; k < j; ++k) {
      if (labels[order[k]] >= 0.5f) {
        pos_rank_sum += rank;
        ++n_pos;
      }
    }
    i = j;
  }
  const size_t n_neg = n - n_pos;
  if (n_pos == 0 || n_neg == 0) return std::nan("");
  const double u = pos_rank_sum - static_cast<double>(n_pos) * (static_cast<double>(n_pos) + 1) / 2;
  return u / (static_cast<double>(n_pos) * static_cast<double>(n_neg));
}

}  // namespace dodont::instruction
