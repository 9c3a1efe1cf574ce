#include "robocut/learn/mlp.hpp"

#include <Eigen/QR>
#include <cmath>
#include <utility>

#include "robocut/common/error.hpp"

namespace robocut::learn {

Mlp::Mlp(std::vector<int> sizes) : sizes_(std::move(sizes)) {
  if (sizes_.size() < 2) throw UsageError("an MLP needs at least an input and an output size");
  Eigen::Index off = 0;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    if (sizes_[l] < 1 || sizes_[l + 1] < 1) throw UsageError("MLP layer sizes must be >= 1");
    w_off_.push_back(off);
    off += static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1];
    b_off_.push_back(off);
    off += sizes_[l + 1];
  }
  params_ = Eigen::VectorXd::Zero(off);
  for (int s : sizes_) act_.emplace_back(Eigen::VectorXd::Zero(s));
}

Mlp::MapM Mlp::w(std::size_t l) noexcept {
  return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]};
}
Mlp::MapV Mlp::b(std::size_t l) noexcept { return {params_.data() + b_off_[l], sizes_[l + 1]}; }
Eigen::Map<const Eigen::MatrixXd> Mlp::w(std::size_t l) const noexcept {
  return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]};
}
Eigen::Map<const Eigen::VectorXd> Mlp::b(std::size_t l) const noexcept {
  return {params_.data() + b_off_[l], sizes_[l + 1]};
}

void Mlp::init_orthogonal(common::Rng& rng, double output_gain) {
  const std::size_t n = sizes_.size() - 1;
  for (std::size_t l = 0; l < n; ++l) {
    const int rows = sizes_[l + 1], cols = sizes_[l];
    // QR of a Gaussian matrix gives a uniformly distributed orthogonal factor (sign-fixed by
    // the diagonal of R); its first rows x cols block has orthonormal rows or columns.
    const int k = std::max(rows, cols);
    Eigen::MatrixXd g(k, k);
    for (Eigen::Index j = 0; j < k; ++j)
      for (Eigen::Index i = 0; i < k; ++i) g(i, j) = rng.normal();
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(g);
    Eigen::MatrixXd q = qr.householderQ();
    const Eigen::MatrixXd r = qr.matrixQR().triangularView<Eigen::Upper>();
    for (Eigen::Index j = 0; j < k; ++j)
      if (r(j, j) < 0) q.col(j) = -q.col(j);
    const double gain = l + 1 == n ? output_gain : std::sqrt(2.0);
    w(l) = gain * q.topLeftCorner(rows, cols);
    b(l).setZero();
  }
}

const Eigen::VectorXd& Mlp::rt_forward(const double* x) noexcept {
  const std::size_t n = sizes_.size() - 1;
  act_[0] = Eigen::Map<const Eigen::VectorXd>(x, sizes_[0]);
  for (std::size_t l = 0; l < n; ++l) {
    act_[l + 1].noalias() = w(l) * act_[l];
    act_[l + 1] += b(l);
    if (l + 1 < n) act_[l + 1] = act_[l + 1].cwiseMax(0.0);
  }
  return act_[n];
}

const Eigen::MatrixXd& Mlp::forward_batch(const Eigen::MatrixXd& x) {
  if (x.rows() != inputs()) throw UsageError("MLP input has the wrong number of rows");
  const std::size_t n = sizes_.size() - 1;
  batch_act_.resize(n + 1);
  batch_act_[0] = x;
  for (std::size_t l = 0; l < n; ++l) {
    batch_act_[l + 1].noalias() = w(l) * batch_act_[l];
    batch_act_[l + 1].colwise() += b(l);
    if (l + 1 < n) batch_act_[l + 1] = batch_act_[l + 1].cwiseMax(0.0);
  }
  return batch_act_[n];
}

Eigen::MatrixXd Mlp::backward_batch(const Eigen::MatrixXd& dout, Eigen::VectorXd& grad) {
  const std::size_t n = sizes_.size() - 1;
  if (batch_act_.size() != n + 1 || dout.rows() != outputs() || dout.cols() != batch_act_[0].cols())
    throw UsageError("MLP backward pass without a matching forward pass");
  if (grad.size() != params_.size()) throw UsageError("MLP gradient has the wrong size");
  Eigen::MatrixXd delta = dout;  // d loss / d pre-activation of layer l's output
  for (std::size_t l = n; l-- > 0;) {
    Eigen::Map<Eigen::MatrixXd> gw(grad.data() + w_off_[l], sizes_[l + 1], sizes_[l]);
    Eigen::Map<Eigen::VectorXd> gb(grad.data() + b_off_[l], sizes_[l + 1]);
    gw.noalias() += delta * batch_act_[l].transpose();
    gb += delta.rowwise().sum();
    Eigen::MatrixXd prev = w(l).transpose() * delta;
    if (l > 0) prev = (batch_act_[l].array() > 0.0).select(prev, 0.0);  // ReLU'
    delta = std::move(prev);
  }
  return delta;
}

Adam::Adam(Eigen::Index n, double beta1, double beta2, double eps)
    : b1_(beta1),
      b2_(beta2),
      eps_(eps),
      m_(Eigen::VectorXd::Zero(n)),
      v_(Eigen::VectorXd::Zero(n)) {}

void Adam::step(Eigen::VectorXd& params, const Eigen::VectorXd& grad, double lr) {
  ++t_;
  m_ = b1_ * m_ + (1 - b1_) * grad;
  v_ = b2_ * v_ + (1 - b2_) * grad.cwiseAbs2();
  const double c1 = 1.0 - std::pow(b1_, static_cast<double>(t_));
  const double c2 = 1.0 - std::pow(b2_, static_cast<double>(t_));
  params.array() -= lr * (m_.array() / c1) / ((v_.array() / c2).sqrt() + eps_);
}

}  // namespace robocut::learn
