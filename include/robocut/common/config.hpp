// Typed, validated configuration loaded from firmware_cfg/robocut.toml.
// Every key has the default given here; the shipped file documents each one.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace robocut::common {

struct RobotConfig {
  std::string host = "127.0.0.1";    ///< controller address
  int rtde_port = 30004;             ///< RTDE
  int dashboard_port = 29999;        ///< dashboard server
  int primary_port = 30001;          ///< primary interface (receives the control program)
  double rtde_frequency_hz = 500.0;  ///< output recipe frequency (e-Series: 1..500)
  double read_timeout_ms = 50.0;     ///< no data package for this long is a fault
  /// The control program's RTDE input watchdog: the controller stops the program when no input
  /// package arrives for 1 / watchdog_hz (written into the program at upload).
  double watchdog_hz = 10.0;
  std::string control_script = "robocut_control.script";  ///< relative to the config file
};

struct NetFtConfig {
  std::string host = "127.0.0.1";
  int port = 49152;
  double rate_hz = 1000.0;  ///< RDT rate the sensor is set to; the measured rate must agree
  std::string calibration = "device";    ///< "device": counts per unit and units from the sensor's
                                         ///< netftapi2.xml (config as fallback); "config": these
  int http_port = 80;                    ///< the sensor's web server (netftapi2.xml)
  std::string mode = "realtime";         ///< "realtime" (0x0002) or "buffered" (0x0003)
  double counts_per_force = 1'000'000;   ///< counts per N
  double counts_per_torque = 1'000'000;  ///< counts per N m
  std::string family = "netft";          ///< status-word map: "netft" or "axia"
};

struct CanConfig {
  std::string interface = "can0";
  std::string protocol = "ati_oem";  ///< "ati_oem" (Net CAN OEM) or "netft_basic"
  int base_id = 0;                   ///< 0..127, CAN id = base << 4 | opcode
  double receive_timeout_ms = 20.0;
  double rate_hz = 1000.0;  ///< gauge polling rate; the measured rate must agree
};

/// A recorded F/T file played as the sensor (transport = "file").
struct FileSensorConfig {
  std::string path;          ///< robocut session log or ROS rostopic echo -p WrenchStamped CSV
  std::string end = "stop";  ///< at the end of the file: "stop" (the sensor goes quiet) or "loop"
};

struct SensorConfig {
  std::string transport = "netft_udp";  ///< "netft_udp", "can" or "file"
  FileSensorConfig file;
  NetFtConfig netft;
  CanConfig can;
  double filter_cutoff_hz = 30.0;  ///< 2nd-order Butterworth low-pass before decimation
  std::string gravity_file;        ///< calibration written by robocut-ft-calib ("" = none)
  /// Flange-to-sensor rotation (roll, pitch, yaw about the flange's fixed x, y, z) [deg]: the
  /// adapter's clocking. The sensor frame in the flange frame: R = Rz(yaw) Ry(pitch) Rx(roll).
  std::array<double, 3> mount_rpy_deg{0.0, 0.0, 0.0};
  std::array<double, 3> mount_offset_m{0.0, 0.0, 0.0};  ///< sensor origin in the flange frame [m]
  int tare_samples = 50;         ///< samples a tare averages (start-up and every approach)
  double rate_tolerance = 0.10;  ///< measured rate this far off the configured one: refused
  double static_check_n = 3.0;   ///< with gravity_file: start-up refuses a compensated static
                                 ///< force beyond this, or a load not along gravity
  bool log_raw = false;          ///< session logs also carry the raw sensor-frame wrench
  /// The configured sample rate of the live transport (netft.rate_hz or can.rate_hz), 0 for a
  /// recorded ("file") sensor.
  [[nodiscard]] double stream_rate_hz() const {
    return transport == "can" ? can.rate_hz : transport == "netft_udp" ? netft.rate_hz : 0.0;
  }
};

struct ForcePidConfig {
  double kp = 0.0006;                ///< [m/s per N] of force error
  double ki = 0.0;                   ///< [m/s per N s]
  double kd = 0.0;                   ///< [m/s per N/s]
  double derivative_cutoff_hz = 10;  ///< low-pass on the measurement used by the D term
  double integral_limit_mps = 0.02;  ///< anti-windup bound on Ki * integral [m/s]
};

struct SawConfig {
  double amplitude_m = 0.02;  ///< sawing displacement bound, +-
  double kp_per_s = 20.0;     ///< x position gain [1/s]
};

struct ControlConfig {
  double period_ms = 10.0;            ///< control period (100 Hz default; 2..10 ms)
  int policy_decimation = 10;         ///< set-points may change every Nth tick (10 Hz)
  double target_force_min_n = -30.0;  ///< Fz~ lower bound (paper: -30 N)
  double target_force_max_n = 0.0;    ///< Fz~ upper bound
  double saw_speed_max_cm_s = 2.0;    ///< Vs~ upper bound (paper: 2 cm/s)
  double max_speed_z_mps = 0.0115;    ///< commanded vertical speed limit
  double max_accel_z_mps2 = 0.5;      ///< commanded vertical acceleration limit
  double max_speed_x_mps = 0.05;      ///< commanded sawing speed limit
  double max_accel_x_mps2 = 1.0;      ///< commanded sawing acceleration limit
  double contact_force_n = 0.5;       ///< Fz this far below free air (3 ticks) is contact
  double approach_speed_mps = 0.01;   ///< descent speed while looking for contact
  double stop_decel_mps2 = 2.0;       ///< deceleration of every stop (and after a killed move)
  ForcePidConfig pid;
  SawConfig saw;
};

struct SafetyConfig {
  double force_limit_n = 60.0;    ///< any |force component| beyond this latches force_limit
  double torque_limit_nm = 15.0;  ///< any |torque component| beyond this latches force_limit (60 N
                                  ///< at the 0.2 m edge is 12 N m)
  double sensor_max_age_ms = 20.0;  ///< sensor sample older than this latches sensor_stale
  double robot_max_age_ms = 20.0;   ///< robot state older than this latches robot_stale
  double slice_timeout_s = 20.0;    ///< a slice not through by then ends as stuck
  std::array<double, 3> workspace_min_m{-0.8, -0.8, -0.05};
  std::array<double, 3> workspace_max_m{0.8, 0.8, 0.8};  ///< box for the knife's edge
  double blackbox_seconds = 5.0;                         ///< state kept for the fault dump
  bool allow_reduced_mode = false;  ///< false: the controller's reduced mode is a fault
  /// Who may unlock a protective stop: "root" (robocutctl reset --protective-stop as root) or
  /// "digital_input" (a button wired to the controller, read over RTDE) - never the group's
  /// ordinary reset.
  std::string protective_stop_ack = "root";
  int protective_stop_ack_input = 0;  ///< standard digital input of the button (0..7)
};

/// Where the food sits in the cell (base frame), and where each knife's edge is. Positions are
/// of the edge of the knife that is down; the TCP follows from that knife's offset, so board
/// height, workspace and the first approach hold for either knife. robocutd --sim takes these
/// from the simulated plant instead.
struct CellConfig {
  std::array<double, 3> start_edge_m{0.0, -0.40, 0.11};  ///< edge above the first slice [m]
  double board_z_m = 0.0;  ///< height of the board's top (where the edge touches it) [m]
  /// Edge of the fruit knife (index 0) and of the serrated knife (1) relative to the TCP, base
  /// frame, with that knife down [m]. Measured on the mount: never exactly alike.
  std::array<std::array<double, 3>, 2> edge_offset_m{{{0.0, 0.0, -0.19}, {0.0, 0.0, -0.19}}};
  double slice_thickness_m = 0.01;  ///< advance along +y between slices
  double retract_m = 0.03;          ///< lift above the contact height after a slice
  double move_speed_mps = 0.1;      ///< point-to-point moves
  double move_accel_mps2 = 0.5;
};

struct ThreadConfig {
  int priority = 80;  ///< SCHED_FIFO 1..99
  int cpu = -1;       ///< CPU to pin to, -1 = no pinning
};

struct ThreadsConfig {
  std::string rt_policy = "best_effort";  ///< "enforce" or "best_effort"
  ThreadConfig control{80, -1};
  ThreadConfig sensor{85, -1};
  ThreadConfig rtde{84, -1};
  int learner_nice = 10;  ///< 0..19
  /// Wake-up latency bound held on /dev/cpu_dma_latency while the daemon runs [us]; -1: none.
  int cpu_dma_latency_us = 0;
  /// The control tick wakes this long after an F/T sample: its timer phase-locks to the sensor
  /// stream (rt::PhaseLock) [us]; -1: a free-running timer.
  int sensor_phase_us = 100;
};

struct PathsConfig {
  std::string socket = "/run/robocut/robocutd.sock";
  std::string log_dir = "/var/lib/robocut/logs";
  std::string model_dir = "/var/lib/robocut/models";
  double log_cap_mb = 2048.0;  ///< total size of the logs (*.csv) in log_dir
  /// A recording is refused when the log directory's file system has less free space than
  /// this (it would hit ENOSPC mid-cut); 0 = no floor.
  double log_min_free_mb = 64.0;
  /// At the cap, delete the oldest session logs (never black boxes, never the one being
  /// written) down to 90 % of it; false: refuse new recordings and stop a running one instead.
  bool log_rotate = true;
  std::string command_group = "robocut";  ///< group allowed to send motion commands
  std::string knife_model = "models/knife_default.model";  ///< relative to the config file
  /// Pre-trained PPO models of the two knives (relative to the config file): select-knife loads
  /// the chosen knife's, a PPO cut starts from the one of the knife that is down.
  std::string fruit_policy = "models/ppo_fruit_cucumber.model";
  std::string serrated_policy = "models/ppo_serrated_baguette.model";
};

/// The paper's per-step reward r = -k_e (|E^x| + |E^z|) + k_z dz (docs/metrics.md: values and
/// why). Units: k_e per joule, k_z per metre of downward progress, the penalty in reward units.
struct RewardConfig {
  double k_energy_per_j = 10.0;      ///< K_e: 100 mJ in a step costs 1
  double k_progress_per_m = 1000.0;  ///< K_z: 1 mm down in a step (1 cm/s) earns 1
  double timeout_penalty = 10.0;     ///< subtracted on the step that ends a slice at the time-out
  double gamma = 0.9;                ///< discount of the reported per-episode return (PPO's)
};

/// The PPO set-point tuner (docs/learning.md: every value, and where it comes from).
struct LearnConfig {
  int hidden_layers = 3;        ///< paper: 3 hidden layers
  int hidden_units = 128;       ///< paper: 128 units, ReLU
  int epochs = 10;              ///< paper: 10 epochs per update (one update per episode)
  int minibatch = 64;           ///< paper: batch 64
  double learning_rate = 1e-3;  ///< paper: Adam, 1e-3
  /// Adam's rate when a pre-trained model is fine-tuned (its schedule restarts at this rate)
  double fine_tune_learning_rate = 3e-4;
  double lr_decay = 0.3;            ///< paper: x0.3 ...
  int lr_decay_every_epochs = 500;  ///< ... every 500 epochs = 50 updates (docs/learning.md)
  double clip = 0.2;                ///< paper: clip 0.2
  double gae_lambda = 0.95;         ///< paper: lambda 0.95 (gamma is reward.gamma, 0.9)
  double entropy_coef = 0.01;       ///< entropy bonus
  /// Entropy bonus while a pre-trained model is fine-tuned (docs/learning.md)
  double fine_tune_entropy_coef = 0.003;
  double value_coef = 0.5;     ///< weight of the value loss
  double max_grad_norm = 0.5;  ///< global gradient-norm clip
  double target_kl = 0.02;  ///< an epoch whose approximate KL exceeds 1.5 x this stops the update
  /// Importance weights pi_prox / pi_behaviour of an episode that ran on an older policy are
  /// truncated at this (docs/learning.md, "The hand-off's lag").
  double max_importance_weight = 2.0;
  double obs_clip = 5.0;         ///< normalised observations are clipped to +-this
  int random_init_episodes = 5;  ///< paper: random initial set-points for the first 5 episodes
  double fz_unit_n = 2.0;        ///< one action unit on Fz~ [N]
  double vs_unit_cm_s = 0.2;     ///< one action unit on Vs~ [cm/s]
  int seed = 1;                  ///< initial weights and action sampling
};

/// Live telemetry: the status snapshot as JSON over UDP (PlotJuggler's UDP JSON source).
struct TelemetryConfig {
  bool enabled = false;
  std::string udp_host = "127.0.0.1";  ///< IPv4 address to send to (loopback or the LAN)
  int udp_port = 9870;
  double rate_hz = 50.0;  ///< datagrams per second (1..500)
};

struct Config {
  std::string source;  ///< file the configuration came from ("" for built-in defaults)
  TelemetryConfig telemetry;
  RobotConfig robot;
  SensorConfig sensor;
  ControlConfig control;
  SafetyConfig safety;
  RewardConfig reward;
  LearnConfig learn;
  CellConfig cell;
  ThreadsConfig threads;
  PathsConfig paths;
};

/// Load and validate `path`. Throws ConfigError listing every problem found (file:line: key =
/// value: what is allowed), or IoError if the file cannot be read.
Config load_config(const std::string& path);
/// Same, from text; `source_name` is used in messages.
Config parse_config(std::string_view text, const std::string& source_name);
/// The effective configuration as TOML (every key, defaults included).
std::string to_toml(const Config& cfg);
/// FNV-1a 64 digest of to_toml(cfg), hex; identifies a configuration in session logs.
std::string config_digest(const Config& cfg);
/// `path` as written in the configuration: absolute as is, relative to the directory of the
/// configuration file otherwise.
std::string config_relative(const Config& cfg, const std::string& path);

}  // namespace robocut::common
