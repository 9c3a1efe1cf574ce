// robocut-ft-calib: gravity compensation of the knife mount from static poses.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "exit_codes.hpp"
#include "ft_calib_record.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/ft/gravity.hpp"

using namespace robocut;

namespace {
constexpr const char* kHeader = "rx,ry,rz,fx,fy,fz,tx,ty,tz";

std::vector<ft::CalibrationPose> read_poses(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open '" + path + "': " + errno_text(errno));
  std::string line;
  int n = 0;
  if (!std::getline(in, line)) throw FormatError(path + ": empty file");
  ++n;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != kHeader) {
    throw FormatError(
        path + ":1: header must be '" + std::string(kHeader) +
        "' (sensor orientation as a UR rotation vector, then the mean static wrench)");
  }
  std::vector<ft::CalibrationPose> poses;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    double v[9];
    int k = 0;
    while (std::getline(ss, cell, ',')) {
      if (k >= 9) throw FormatError(path + ":" + std::to_string(n) + ": more than 9 columns");
      auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v[k]);
      if (cell.empty() || r.ec != std::errc{} || r.ptr != cell.data() + cell.size() ||
          !std::isfinite(v[k])) {
        throw FormatError(path + ":" + std::to_string(n) + ": column " + std::to_string(k + 1) +
                          ": '" + cell + "' is not a finite number");
      }
      ++k;
    }
    if (k != 9)
      throw FormatError(path + ":" + std::to_string(n) + ": " + std::to_string(k) +
                        " columns, expected 9");
    ft::CalibrationPose p;
    p.r_bs = ft::rotvec_to_matrix({v[0], v[1], v[2]});
    p.reading = {{v[3], v[4], v[5]}, {v[6], v[7], v[8]}};
    poses.push_back(p);
  }
  return poses;
}
}  // namespace

int fit_main(int argc, char** argv) {
  CLI::App app{
      "robocut-ft-calib [fit]: mass, centre of mass and biases of the knife mount from static\n"
      "poses. Input CSV: rx,ry,rz,fx,fy,fz,tx,ty,tz per pose (sensor orientation as a UR rotation\n"
      "vector; mean static reading in N and N m), as `robocut-ft-calib record` writes it. 10 or\n"
      "more poses, tilted about two axes. Also: `robocut-ft-calib record --help`."};
  app.footer(apps::kExitCodesHelp);
  std::string in, out;
  bool json = false;
  double max_res_n = 1.0, max_res_nm = 0.1;
  int max_iter = 200;
  app.add_option("poses", in, "POSES_AND_WRENCHES.csv")->required();
  app.add_option("-o,--output", out, "TOML file for sensor.gravity_file (written atomically)")
      ->required();
  app.add_option("--max-residual-n", max_res_n,
                 "Refuse to write when the force residual RMS exceeds this [N]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-residual-nm", max_res_nm,
                 "Refuse to write when the torque residual RMS exceeds this [N m]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-iterations", max_iter, "Solver iterations before giving up")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_flag("--json", json, "Print the result as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }
  try {
    const auto poses = read_poses(in);
    const auto r = ft::calibrate_gravity(poses, max_iter);
    // Checked before anything is written: a fit that did not converge, or does not explain the
    // readings, must not replace a working gravity file.
    std::string refusal;
    if (!r.converged) {
      refusal = "the fit did not converge within " + std::to_string(r.iterations) +
                " iterations (--max-iterations); check that the poses are static and distinct";
    } else if (r.force_rms_n > max_res_n) {
      refusal = "force residual RMS " + std::to_string(r.force_rms_n) + " N exceeds " +
                std::to_string(max_res_n) +
                " N (--max-residual-n): poses touched or moving, or the readings are not from "
                "this tool";
    } else if (r.torque_rms_nm > max_res_nm) {
      refusal = "torque residual RMS " + std::to_string(r.torque_rms_nm) + " N m exceeds " +
                std::to_string(max_res_nm) + " N m (--max-residual-nm)";
    }
    if (!refusal.empty()) {
      if (json) {
        std::cout << nlohmann::json{{"poses", poses.size()},
                                    {"converged", r.converged},
                                    {"iterations", r.iterations},
                                    {"force_rms_n", r.force_rms_n},
                                    {"torque_rms_nm", r.torque_rms_nm},
                                    {"written", false},
                                    {"error", refusal}}
                         .dump(2)
                  << '\n';
      }
      std::fprintf(stderr, "robocut-ft-calib: %s; %s not written\n", refusal.c_str(), out.c_str());
      return 1;
    }
    common::write_file_atomic(
        out, r.model.to_toml(r.force_rms_n, r.torque_rms_nm, static_cast<int>(poses.size())));
    if (json) {
      std::cout << nlohmann::json{{"poses", poses.size()},
                                  {"mass_kg", r.model.mass_kg},
                                  {"com_m",
                                   {r.model.com_m.x(), r.model.com_m.y(), r.model.com_m.z()}},
                                  {"force_bias_n",
                                   {r.model.force_bias_n.x(), r.model.force_bias_n.y(),
                                    r.model.force_bias_n.z()}},
                                  {"torque_bias_nm",
                                   {r.model.torque_bias_nm.x(), r.model.torque_bias_nm.y(),
                                    r.model.torque_bias_nm.z()}},
                                  {"force_rms_n", r.force_rms_n},
                                  {"torque_rms_nm", r.torque_rms_nm},
                                  {"pose_residual_n", r.pose_residual},
                                  {"converged", r.converged},
                                  {"iterations", r.iterations},
                                  {"written", true},
                                  {"output", out}}
                       .dump(2)
                << '\n';
    } else {
      std::printf("%zu poses: mass %.4f kg, centre of mass (%.4f, %.4f, %.4f) m\n", poses.size(),
                  r.model.mass_kg, r.model.com_m.x(), r.model.com_m.y(), r.model.com_m.z());
      std::printf("  force bias (%.3f, %.3f, %.3f) N, torque bias (%.4f, %.4f, %.4f) N m\n",
                  r.model.force_bias_n.x(), r.model.force_bias_n.y(), r.model.force_bias_n.z(),
                  r.model.torque_bias_nm.x(), r.model.torque_bias_nm.y(),
                  r.model.torque_bias_nm.z());
      std::printf("  residual RMS %.3f N, %.4f N m after %d iterations\n", r.force_rms_n,
                  r.torque_rms_nm, r.iterations);
      for (std::size_t i = 0; i < r.pose_residual.size(); ++i) {
        if (r.pose_residual[i] > 3 * r.force_rms_n + 0.5) {
          std::printf("  pose %zu is an outlier (%.2f N): was the tool touched or moving?\n", i + 1,
                      r.pose_residual[i]);
        }
      }
      std::printf("  wrote %s\n", out.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    return apps::report_error("robocut-ft-calib", e);
  }
}

int main(int argc, char** argv) {
  // `record` records poses; `fit` (or no subcommand, as before) fits them.
  if (argc > 1 && std::string(argv[1]) == "record")
    return robocut::ftcalib::record_main(argc - 1, argv + 1);
  if (argc > 1 && std::string(argv[1]) == "fit") return fit_main(argc - 1, argv + 1);
  return fit_main(argc, argv);
}
