// A small fully connected network (ReLU hidden layers, linear output) in Eigen, for the PPO
// actor and critic.
//
// All parameters live in one contiguous vector (Adam, gradient-norm clipping, the model file and
// the weight hand-off to the control thread each see one buffer); the layers are views into it.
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

class Mlp {
 public:
  /// `sizes` = {inputs, hidden..., outputs}; at least one layer.
  explicit Mlp(std::vector<int> sizes);

  /// Orthogonal initialisation (Saxe et al.; the PPO implementation details): hidden layers with
  /// gain sqrt(2), the output layer with `output_gain` (0.01 for policy logits, 1 for a value);
  /// biases zero. Deterministic for a seed.
  void init_orthogonal(common::Rng& rng, double output_gain);

  /// One input (`inputs()` values); the outputs stay valid until the next call. RT-safe.
  const Eigen::VectorXd& rt_forward(const double* x) noexcept;

  /// Batch pass: `x` is inputs x batch. Keeps the activations for backward_batch().
  const Eigen::MatrixXd& forward_batch(const Eigen::MatrixXd& x);
  /// Gradient of a loss with d loss / d output = `dout` (outputs x batch, for the last
  /// forward_batch), added to `grad` (size num_params()). Returns d loss / d input.
  Eigen::MatrixXd backward_batch(const Eigen::MatrixXd& dout, Eigen::VectorXd& grad);

  [[nodiscard]] int inputs() const noexcept { return sizes_.front(); }
  [[nodiscard]] int outputs() const noexcept { return sizes_.back(); }
  [[nodiscard]] const std::vector<int>& sizes() const noexcept { return sizes_; }
  [[nodiscard]] Eigen::Index num_params() const noexcept { return params_.size(); }
  Eigen::VectorXd& params() noexcept { return params_; }
  [[nodiscard]] const Eigen::VectorXd& params() const noexcept { return params_; }
  /// Copy the parameters of a network of the same shape (no allocation). RT-safe.
  void copy_params_from(const Eigen::VectorXd& p) noexcept { params_ = p; }

 private:
  using MapM = Eigen::Map<Eigen::MatrixXd>;
  using MapV = Eigen::Map<Eigen::VectorXd>;
  [[nodiscard]] MapM w(std::size_t l) noexcept;
  [[nodiscard]] MapV b(std::size_t l) noexcept;
  [[nodiscard]] Eigen::Map<const Eigen::MatrixXd> w(std::size_t l) const noexcept;
  [[nodiscard]] Eigen::Map<const Eigen::VectorXd> b(std::size_t l) const noexcept;

  std::vector<int> sizes_;
  std::vector<Eigen::Index> w_off_, b_off_;
  Eigen::VectorXd params_;
  std::vector<Eigen::VectorXd> act_;        // rt_forward activations, one per layer boundary
  std::vector<Eigen::MatrixXd> batch_act_;  // forward_batch activations (post-ReLU)
};

/// Adam (Kingma & Ba) over one parameter vector, with bias correction.
class Adam {
 public:
  explicit Adam(Eigen::Index n, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8);
  void step(Eigen::VectorXd& params, const Eigen::VectorXd& grad, double lr);
  [[nodiscard]] std::int64_t steps() const noexcept { return t_; }
  Eigen::VectorXd& m() noexcept { return m_; }
  Eigen::VectorXd& v() noexcept { return v_; }
  [[nodiscard]] const Eigen::VectorXd& m() const noexcept { return m_; }
  [[nodiscard]] const Eigen::VectorXd& v() const noexcept { return v_; }
  void set_steps(std::int64_t t) noexcept { t_ = t; }

 private:
  double b1_, b2_, eps_;
  std::int64_t t_ = 0;
  Eigen::VectorXd m_, v_;
};

}  // namespace robocut::learn
