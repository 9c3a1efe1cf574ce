// The simulated cell behind the device protocols, as robocut-sim serve runs it (and robocutd --sim
// starts it as a child process): the plant, the simulated UR5e, and its RTDE, dashboard/primary
// and Net F/T servers on loopback. Their threads run at SCHED_FIFO `rt_priority` when the
// process may (a stand-in keeps time like the hardware it replaces); when it may not, that is
// said once in realtime_warning().
//
// A control channel (JSON lines: robocut-sim serve --control-stdin) puts faults on the devices,
// another food in the vise, and reports the cell's geometry. Thread contract: the control calls
// from one thread; the servers run their own.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <memory>
#include <string>

#include "robocut/common/config.hpp"
#include "robocut/sim/dashboard_server.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/netft_server.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/sim/sim_robot.hpp"

namespace robocut::sim {

struct ServedCellOptions {
  std::string food = "cucumber";
  std::uint64_t seed = 1;
  KnifeId knife = KnifeId::kFruit;  ///< down at the start
  int rtde_port = 30004, dashboard_port = 29999, primary_port = 30001, netft_port = 49152;
  int netft_http_port = 0;   ///< the sensor's web page (netftapi2.xml); 0 kernel-assigned
  NetFtServerOptions netft;  ///< rate and fault knobs (its port is netft_port)
  int rt_priority = 70;      ///< SCHED_FIFO of the server threads (0: SCHED_OTHER)
  std::array<double, 3> sensor_mount_rpy_deg{0.0, 0.0, 0.0};  ///< the sensor's adapter
};

class ServedCell {
 public:
  ServedCell(const FoodLibrary& foods, const KnifeLibrary& knives, const ServedCellOptions& o);
  ~ServedCell();
  /// Bind and start the servers; throws IoError naming the port.
  void start();
  void stop();

  /// Ports, food and geometry as one JSON object (what robocut-sim serve prints first).
  [[nodiscard]] nlohmann::json describe() const;
  /// A robocutd configuration from `base` that reaches this cell (ports, geometry, absolute
  /// paths of the program and the model).
  [[nodiscard]] common::Config live_config(const common::Config& base) const;
  /// One control request: {"cmd":"fault","fault":NAME[,"input":N]} | {"cmd":"load_food",
  /// "food":F[,"seed":S]} | {"cmd":"describe"}. Returns the reply ({"ok":true,...} or
  /// {"ok":false,"error":...}); never throws.
  nlohmann::json control(const nlohmann::json& request);
  /// The fault names control() takes.
  static const std::vector<std::string>& fault_names();

  SimRobot& robot() noexcept { return *robot_; }
  RtdeServer& rtde() noexcept { return *rtde_; }
  NetFtServer& netft() noexcept { return *netft_; }
  DashboardServer& dashboard() noexcept { return *dash_; }
  [[nodiscard]] const std::string& food() const noexcept { return food_; }
  [[nodiscard]] std::string realtime_warning() const;
  /// The load on the simulated sensor and its bias now, as robocut-ft-calib would fit it.
  [[nodiscard]] ft::GravityModel true_gravity_model() const {
    return plant_->sensor().true_gravity_model();
  }

 private:
  const FoodLibrary& foods_;
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<SimRobot> robot_;
  std::unique_ptr<RtdeServer> rtde_;
  std::unique_ptr<NetFtServer> netft_;
  std::unique_ptr<DashboardServer> dash_;
  std::string food_;
  int rt_priority_ = 0;
  bool memory_locked_ = false;
  bool started_ = false;
};

}  // namespace robocut::sim
