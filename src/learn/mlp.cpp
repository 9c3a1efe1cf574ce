#include "robocut/learn/mlp.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <utility>

#include "robocut/common/error.hpp"

namespace robocut::learn {

template <class T>
BasicMlp<T>::BasicMlp(std::vector<int> sizes) : sizes_(std::move(sizes)) {
  if (sizes_.size() < 2) throw UsageError("an MLP needs at least an input and an output size");
  Eigen::Index off = 0;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    if (sizes_[l] < 1 || sizes_[l + 1] < 1) throw UsageError("MLP layer sizes must be >= 1");
    w_off_.push_back(off);
    off += static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1];
    b_off_.push_back(off);
    off += sizes_[l + 1];
  }
  params_ = Vec::Zero(off);
  for (int s : sizes_) act_.emplace_back(Vec::Zero(s));
}

template <class T>
typename BasicMlp<T>::MapM BasicMlp<T>::w(std::size_t l) noexcept {
  return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]};
}
template <class T>
typename BasicMlp<T>::MapV BasicMlp<T>::b(std::size_t l) noexcept {
  return {params_.data() + b_off_[l], sizes_[l + 1]};
}
template <class T>
Eigen::Map<const typename BasicMlp<T>::Mat> BasicMlp<T>::w(std::size_t l) const noexcept {
  return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]};
}
template <class T>
Eigen::Map<const typename BasicMlp<T>::Vec> BasicMlp<T>::b(std::size_t l) const noexcept {
  return {params_.data() + b_off_[l], sizes_[l + 1]};
}

template <class T>
void BasicMlp<T>::init_orthogonal(common::Rng& rng, double output_gain) {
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
    w(l) = (gain * q.topLeftCorner(rows, cols)).template cast<T>();
    b(l).setZero();
  }
}

template <class T>
const typename BasicMlp<T>::Vec& BasicMlp<T>::rt_forward(const T* x) noexcept {
  const std::size_t n = sizes_.size() - 1;
  act_[0] = Eigen::Map<const Vec>(x, sizes_[0]);
  for (std::size_t l = 0; l < n; ++l) {
    act_[l + 1].noalias() = w(l) * act_[l];
    act_[l + 1] += b(l);
    if (l + 1 < n) act_[l + 1] = act_[l + 1].cwiseMax(T(0));
  }
  return act_[n];
}

template <class T>
const typename BasicMlp<T>::Mat& BasicMlp<T>::forward_batch(const Mat& x) {
  if (x.rows() != inputs()) throw UsageError("MLP input has the wrong number of rows");
  const std::size_t n = sizes_.size() - 1;
  batch_act_.resize(n + 1);
  batch_act_[0] = x;
  for (std::size_t l = 0; l < n; ++l) {
    batch_act_[l + 1].noalias() = w(l) * batch_act_[l];
    batch_act_[l + 1].colwise() += b(l);
    if (l + 1 < n) batch_act_[l + 1] = batch_act_[l + 1].cwiseMax(T(0));
  }
  return batch_act_[n];
}

template <class T>
typename BasicMlp<T>::Mat BasicMlp<T>::backward_batch(const Mat& dout, Vec& grad,
                                                      bool want_input_grad) {
  const std::size_t n = sizes_.size() - 1;
  if (batch_act_.size() != n + 1 || dout.rows() != outputs() || dout.cols() != batch_act_[0].cols())
    throw UsageError("MLP backward pass without a matching forward pass");
  if (grad.size() != params_.size()) throw UsageError("MLP gradient has the wrong size");
  delta_ = dout;  // d loss / d pre-activation of layer l's output
  for (std::size_t l = n; l-- > 0;) {
    Eigen::Map<Mat> gw(grad.data() + w_off_[l], sizes_[l + 1], sizes_[l]);
    Eigen::Map<Vec> gb(grad.data() + b_off_[l], sizes_[l + 1]);
    gw.noalias() += delta_ * batch_act_[l].transpose();
    gb += delta_.rowwise().sum();
    if (l == 0 && !want_input_grad) return Mat();
    prev_.noalias() = w(l).transpose() * delta_;
    if (l > 0) prev_ = (batch_act_[l].array() > T(0)).select(prev_, T(0));  // ReLU'
    delta_.swap(prev_);
  }
  return delta_;
}

template class BasicMlp<float>;
template class BasicMlp<double>;

Adam::Adam(Eigen::Index n, double beta1, double beta2, double eps)
    : b1_(beta1), b2_(beta2), eps_(eps), m_(VecR::Zero(n)), v_(VecR::Zero(n)) {}

void Adam::step(VecR& params, const VecR& grad, double lr) {
  ++t_;
  // The scalars in double, rounded once; the per-parameter work in Real.
  const auto b1 = static_cast<Real>(b1_), b2 = static_cast<Real>(b2_);
  const auto nb1 = static_cast<Real>(1.0 - b1_), nb2 = static_cast<Real>(1.0 - b2_);
  const auto c1 = static_cast<Real>(1.0 - std::pow(b1_, static_cast<double>(t_)));
  const auto c2 = static_cast<Real>(1.0 - std::pow(b2_, static_cast<double>(t_)));
  const auto step = static_cast<Real>(lr), eps = static_cast<Real>(eps_);
  m_ = b1 * m_ + nb1 * grad;
  v_ = b2 * v_ + nb2 * grad.cwiseAbs2();
  params.array() -= step * (m_.array() / c1) / ((v_.array() / c2).sqrt() + eps);
}

}  // namespace robocut::learn
