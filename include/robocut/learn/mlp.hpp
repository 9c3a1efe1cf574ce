// A small fully connected network (ReLU hidden layers, linear output) in Eigen, for the PPO
// actor and critic.
//
// All parameters live in one contiguous vector (Adam, gradient-norm clipping, the model file and
// the weight hand-off to the control thread each see one buffer); the layers are views into it.
//
// Precision: the learner computes in single precision (`Real` = float), as PPO implementations
// generally do: float packs twice as many values into a SIMD register as double, so the batch
// passes and Adam run about twice as fast, and PPO's own sampling noise is orders of magnitude
// above float's rounding (docs/learning.md, "Precision"). The network is a template so the
// gradient check can run the same code in double (tests/learn/ppo_test.cpp).
//
// Thread contract: rt_forward() is RT-safe and allocation-free (activations are sized at
// construction) and may run on the control thread on its own copy of the network; the batch
// passes (forward_batch, backward_batch) allocate and belong to the learner thread.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "robocut/common/random.hpp"

namespace robocut::learn {

/// The learner's scalar type (see the file comment).
using Real = float;

template <class T>
class BasicMlp {
 public:
  using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
  using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

  /// `sizes` = {inputs, hidden..., outputs}; at least one layer.
  explicit BasicMlp(std::vector<int> sizes);

  /// Orthogonal initialisation (Saxe et al.; the PPO implementation details): hidden layers with
  /// gain sqrt(2), the output layer with `output_gain` (0.01 for policy logits, 1 for a value);
  /// biases zero. Deterministic for a seed (the factor is computed in double, then rounded).
  void init_orthogonal(common::Rng& rng, double output_gain);

  /// One input (`inputs()` values); the outputs stay valid until the next call. RT-safe.
  const Vec& rt_forward(const T* x) noexcept;

  /// Batch pass: `x` is inputs x batch. Keeps the activations for backward_batch().
  const Mat& forward_batch(const Mat& x);
  /// Gradient of a loss with d loss / d output = `dout` (outputs x batch, for the last
  /// forward_batch), added to `grad` (size num_params()). With `want_input_grad` returns
  /// d loss / d input, otherwise an empty matrix (the first layer's transpose product skipped).
  Mat backward_batch(const Mat& dout, Vec& grad, bool want_input_grad = true);

  [[nodiscard]] int inputs() const noexcept { return sizes_.front(); }
  [[nodiscard]] int outputs() const noexcept { return sizes_.back(); }
  [[nodiscard]] const std::vector<int>& sizes() const noexcept { return sizes_; }
  [[nodiscard]] Eigen::Index num_params() const noexcept { return params_.size(); }
  Vec& params() noexcept { return params_; }
  [[nodiscard]] const Vec& params() const noexcept { return params_; }
  /// Copy the parameters of a network of the same shape (no allocation). RT-safe.
  void copy_params_from(const Vec& p) noexcept { params_ = p; }

 private:
  using MapM = Eigen::Map<Mat>;
  using MapV = Eigen::Map<Vec>;
  [[nodiscard]] MapM w(std::size_t l) noexcept;
  [[nodiscard]] MapV b(std::size_t l) noexcept;
  [[nodiscard]] Eigen::Map<const Mat> w(std::size_t l) const noexcept;
  [[nodiscard]] Eigen::Map<const Vec> b(std::size_t l) const noexcept;

  std::vector<int> sizes_;
  std::vector<Eigen::Index> w_off_, b_off_;
  Vec params_;
  std::vector<Vec> act_;        // rt_forward activations, one per layer boundary
  std::vector<Mat> batch_act_;  // forward_batch activations (post-ReLU)
  Mat delta_, prev_;            // backward_batch's work space, kept between calls
};

extern template class BasicMlp<float>;
extern template class BasicMlp<double>;

/// The actor's and the critic's network.
using Mlp = BasicMlp<Real>;
using VecR = Mlp::Vec;
using MatR = Mlp::Mat;

/// Adam (Kingma & Ba) over one parameter vector, with bias correction; moments in `Real`.
class Adam {
 public:
  explicit Adam(Eigen::Index n, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8);
  void step(VecR& params, const VecR& grad, double lr);
  [[nodiscard]] std::int64_t steps() const noexcept { return t_; }
  VecR& m() noexcept { return m_; }
  VecR& v() noexcept { return v_; }
  [[nodiscard]] const VecR& m() const noexcept { return m_; }
  [[nodiscard]] const VecR& v() const noexcept { return v_; }
  void set_steps(std::int64_t t) noexcept { t_ = t; }

 private:
  double b1_, b2_, eps_;
  std::int64_t t_ = 0;
  VecR m_, v_;
};

}  // namespace robocut::learn
