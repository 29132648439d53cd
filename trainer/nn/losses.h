// Losses with their gradients: each returns the mean loss and writes dL/dinput (same shape).
//
// All reduce by the mean over every element (PyTorch's reduction='mean'), so a [1, batch] critic
// output gets dL/dq = 2 (q - y) / batch from mse_loss.
#pragma once

#include "nn/tensor.h"

namespace dodont::nn {

// mean((pred - target)^2). SAC's critic loss 0.5 MSE(Q1, y) + 0.5 MSE(Q2, y) scales the result.
float mse_loss(const ConstRef& pred, const ConstRef& target, MutRef grad);

// Binary cross-entropy on logits x with labels y in [0, 1]:
// mean(max(x, 0) - x y + log(1 + e^-|x|)), stable for any x; dL/dx = (sigmoid(x) - y) / n.
float bce_with_logits_loss(const ConstRef& logits, const ConstRef& target, MutRef grad);

// Binary cross-entropy on probabilities p (e.g. DoDont's instruction output (tanh(x) + 1) / 2):
// mean(-(y log p + (1 - y) log(1 - p))), with each log clamped to >= -100 as PyTorch's BCELoss
// does, and dL/dp = (p - y) / max(p (1 - p), 1e-12) / n (PyTorch's backward).
float bce_loss(const ConstRef& prob, const ConstRef& target, MutRef grad);

}  // namespace dodont::nn
