// Binary-classifier metrics for held-out validation: accuracy at a threshold and ROC AUC.
#pragma once

#include <vector>

namespace dodont::instruction {

// Fraction of (score >= threshold) == (label >= 0.5).
double accuracy(const std::vector<float>& scores, const std::vector<float>& labels,
                double threshold = 0.5);

// Area under the ROC curve: the probability that a random positive scores above a random negative
// (ties count half; Mann-Whitney U over ranks). NaN when one class is absent.
double roc_auc(const std::vector<float>& scores, const std::vector<float>& labels);

}  // namespace dodont::instruction
