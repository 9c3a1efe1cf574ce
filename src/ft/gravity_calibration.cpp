// Gravity calibration by robust least squares (Ceres): its own library (robocut_ft_calib), so the
// real-time code that compensates with the model does not link the solver.
#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "robocut/common/error.hpp"
#include "robocut/ft/gravity.hpp"

namespace robocut::ft {

namespace {
constexpr double kG = 9.80665;

/// Residual of one pose: 6 values, parameters x = [m, cx, cy, cz, Fb(3), Tb(3)].
struct PoseResidual {
  Eigen::Vector3d g;
  Eigen::Vector3d f, t;
  template <typename T>
  bool operator()(const T* const x, T* r) const {
    const T m = x[0];
    const T cx = x[1], cy = x[2], cz = x[3];
    const T fg[3] = {m * T(g.x()), m * T(g.y()), m * T(g.z())};
    r[0] = T(f.x()) - (fg[0] + x[4]);
    r[1] = T(f.y()) - (fg[1] + x[5]);
    r[2] = T(f.z()) - (fg[2] + x[6]);
    // c x fg
    const T tc[3] = {cy * fg[2] - cz * fg[1], cz * fg[0] - cx * fg[2], cx * fg[1] - cy * fg[0]};
    // Torque residuals weighted x10 so N m and N weigh alike (10 cm lever).
    r[3] = T(10.0) * (T(t.x()) - (tc[0] + x[7]));
    r[4] = T(10.0) * (T(t.y()) - (tc[1] + x[8]));
    r[5] = T(10.0) * (T(t.z()) - (tc[2] + x[9]));
    return true;
  }
};

}  // namespace

CalibrationResult calibrate_gravity(const std::vector<CalibrationPose>& poses, int max_iterations) {
  if (poses.size() < 3) {
    throw InsufficientDataError(
        "gravity calibration needs at least 3 static poses (10 or more spread over "
        "the workspace are better), got " +
        std::to_string(poses.size()));
  }
  // Observability: the gravity directions must span 3-D.
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : poses) mean += gravity_in_sensor(p.r_bs);
  mean /= static_cast<double>(poses.size());
  for (const auto& p : poses) {
    const Eigen::Vector3d d = gravity_in_sensor(p.r_bs) - mean;
    scatter += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / static_cast<double>(poses.size()));
  if (es.eigenvalues().minCoeff() < 0.05) {
    throw InsufficientDataError(
        "the calibration poses do not turn the sensor enough (gravity directions "
        "span less than 3 dimensions): tilt the tool about two different axes");
  }
  double x[10] = {0};
  // Start from the mean force magnitude (mass) to help the robust loss.
  double fmean = 0;
  for (const auto& p : poses) fmean += p.reading.force_n.norm();
  x[0] = fmean / static_cast<double>(poses.size()) / kG;
  ceres::Problem problem;
  for (const auto& p : poses) {
    auto* cost = new ceres::AutoDiffCostFunction<PoseResidual, 6, 10>(
        new PoseResidual{gravity_in_sensor(p.r_bs), p.reading.force_n, p.reading.torque_nm});
    problem.AddResidualBlock(cost, new ceres::CauchyLoss(0.5), x);
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = max_iterations;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary sum;
  ceres::Solve(opt, &problem, &sum);

  CalibrationResult r;
  r.model.mass_kg = x[0];
  r.model.com_m = {x[1], x[2], x[3]};
  r.model.force_bias_n = {x[4], x[5], x[6]};
  r.model.torque_bias_nm = {x[7], x[8], x[9]};
  r.iterations = static_cast<int>(sum.iterations.size());
  r.converged = sum.termination_type == ceres::CONVERGENCE;
  double f2 = 0, t2 = 0;
  for (const auto& p : poses) {
    const auto l = r.model.load(p.r_bs);
    const Eigen::Vector3d df = p.reading.force_n - l.force_n;
    const Eigen::Vector3d dt = p.reading.torque_nm - l.torque_nm;
    f2 += df.squaredNorm();
    t2 += dt.squaredNorm();
    r.pose_residual.push_back(df.norm());
  }
  r.force_rms_n = std::sqrt(f2 / (3.0 * static_cast<double>(poses.size())));
  r.torque_rms_nm = std::sqrt(t2 / (3.0 * static_cast<double>(poses.size())));
  return r;
}

}  // namespace robocut::ft
