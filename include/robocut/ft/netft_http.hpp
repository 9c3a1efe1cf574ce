// The Net F/T's (and Axia's) own description of its active configuration, from its web server:
// GET /netftapi2.xml. robocutd reads counts per force and torque and their units from it at
// start-up (sensor.netft.calibration = "device"), so a sensor re-configured on its web page is
// not misread with stale numbers from robocut.toml; the configuration is the fallback.
//
// Fields (docs/protocols.md): cfgcpf / cfgcpt counts per force / torque unit, scfgfu / scfgtu the
// units (N, lbf, kN, kgf; N-m, Nm, N-mm, Nmm, lbf-in, lbf-ft, kgf-cm), comrdtrate the RDT rate,
// prodname. Values are in the text of the element named.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace robocut::ft {

struct NetFtDeviceConfig {
  std::string product;      ///< prodname ("" if absent)
  double cpf = 0, cpt = 0;  ///< counts per force / torque unit, as the sensor states them
  std::string force_unit, torque_unit;
  double force_unit_si = 1, torque_unit_si = 1;  ///< one unit in N / N m
  double rdt_rate_hz = 0;                        ///< comrdtrate (0 if absent)
  /// Counts per N and per N m.
  [[nodiscard]] double counts_per_n() const noexcept { return cpf / force_unit_si; }
  [[nodiscard]] double counts_per_nm() const noexcept { return cpt / torque_unit_si; }
};

/// One unit in N ("N", "lbf", "kN", "kgf"); FormatError for anything else.
double force_unit_si(std::string_view unit);
/// One unit in N m ("N-m", "Nm", "N-mm", "Nmm", "lbf-in", "lbf-ft", "kgf-cm", "kg-cm").
double torque_unit_si(std::string_view unit);
/// Parse netftapi2.xml. FormatError naming the field that is missing or not a positive number.
NetFtDeviceConfig parse_netftapi2(std::string_view xml);
/// GET http://host:port/netftapi2.xml and parse it; IoError (no answer within `timeout_ms`,
/// refused, not HTTP 200) or FormatError.
NetFtDeviceConfig read_netft_config(const std::string& host, int port, int timeout_ms = 1000);
/// read_netft_config tried up to `attempts` times, each with its own `timeout_ms`: a sensor
/// whose web server is still starting, or one answer lost on a loaded network or host, costs
/// one more timeout instead of the sensor's calibration. Only IoError (no connection, no answer,
/// not HTTP 200) is retried; an answer that does not parse (FormatError) is what the sensor
/// serves and is thrown at once. `on_retry(attempt, why)` is told of each failure that is
/// retried. After the last attempt fails: IoError naming the attempts and the last reason.
NetFtDeviceConfig read_netft_config(const std::string& host, int port, int timeout_ms, int attempts,
                                    const std::function<void(int, const std::string&)>& on_retry);

}  // namespace robocut::ft
