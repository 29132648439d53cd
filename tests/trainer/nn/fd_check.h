// Central finite-difference gradient checks for the NN library's tests.
//
// Tolerance for float32: with step h, a central difference has truncation error ~h^2 |f'''| / 6
// (1.7e-5 |f'''| at h = 1e-2) and rounding error ~eps_f32 |L| / h (about 6e-8 x |L| / 1e-2 =
// 6e-6 |L|), summed over the elements of L = <w, y>. The losses here are O(1)..O(10), so the
// combined error stays below 1e-3; kFdAbsTol leaves a factor ~3 above that, kFdRelTol covers
// large gradients. h = 1e-3 would multiply the rounding term by 10 and h = 1e-1 the truncation
// term by 100: 1e-2 balances the two. DODONT_TOL_SCALE scales both tolerances.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <vector>

#include "nn/layer.h"
#include "nn/rng.h"

namespace dodont::nn::testing {

inline constexpr float kFdStep = 1e-2f;
inline constexpr double kFdAbsTol = 3e-3;
inline constexpr double kFdRelTol = 1e-2;

inline double tol_scale() {
  const char* s = std::getenv("DODONT_TOL_SCALE");
  return s ? std::atof(s) : 1.0;
}

inline Matrix random_matrix(Index rows, Index cols, Rng& rng, float lo = -1.0f, float hi = 1.0f) {
  Matrix m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(lo, hi);
  return m;
}

// Inputs at least `gap` away from 0, for layers with a kink there (ReLU, ELU's second derivative).
inline Matrix random_away_from_zero(Index rows, Index cols, Rng& rng, float gap) {
  Matrix m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) {
    const float v = rng.uniform(gap, 1.0f);
    m.data()[i] = rng.below(2) ? v : -v;
  }
  return m;
}

// Central difference of f with respect to *p, using the step actually representable in float.
template <typename F>
double central_difference(float* p, F&& f) {
  const float saved = *p;
  const float plus = saved + kFdStep, minus = saved - kFdStep;
  *p = plus;
  const double lp = f();
  *p = minus;
  const double lm = f();
  *p = saved;
  return (lp - lm) / (static_cast<double>(plus) - static_cast<double>(minus));
}

inline void expect_close(double numeric, double analytic, const char* what, Index i) {
  const double tol = (kFdAbsTol + kFdRelTol * std::fabs(analytic)) * tol_scale();
  EXPECT_NEAR(numeric, analytic, tol) << what << " element " << i;
}

// Indices to check: all of them up to `limit`, else an evenly spread subset.
inline std::vector<Index> sample_indices(Index n, Index limit) {
  std::vector<Index> out;
  const Index step = n <= limit ? 1 : n / limit;
  for (Index i = 0; i < n; i += step) out.push_back(i);
  return out;
}

// Checks dL/dx and dL/dparams of `layer` at x for L = <w, layer(x)> with a random w.
inline void check_layer_gradients(Layer& layer, Matrix x, uint64_t seed, Index limit = 400) {
  Rng rng(seed);
  const ConstView y0 = layer.forward(x);
  const Matrix w = random_matrix(y0.rows(), y0.cols(), rng);
  auto loss = [&] {
    const ConstView y = layer.forward(x);
    return (y.cast<double>().array() * w.cast<double>().array()).sum();
  };
  std::vector<ParamRef> params;
  layer.params(&params);
  for (const ParamRef& p : params) Eigen::Map<Vector>(p.grad, p.size).setZero();
  layer.forward(x);
  const Matrix dx = layer.backward(w, true);
  ASSERT_EQ(dx.rows(), x.rows());
  ASSERT_EQ(dx.cols(), x.cols());
  std::vector<Vector> grads;
  for (const ParamRef& p : params) grads.push_back(Eigen::Map<Vector>(p.grad, p.size));

  for (Index i : sample_indices(x.size(), limit)) {
    expect_close(central_difference(&x.data()[i], loss), dx.data()[i], "input", i);
  }
  for (size_t k = 0; k < params.size(); ++k) {
    for (Index i : sample_indices(params[k].size, limit)) {
      expect_close(central_difference(&params[k].value[i], loss), grads[k][i],
                   params[k].name.c_str(), i);
    }
  }
}

}  // namespace dodont::nn::testing
