#include "robocut/human/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <thread>

#include "human/fixed.hpp"
#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/ft/source_factory.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::human {
namespace {

using json = nlohmann::json;

std::string fmt(double v, int decimals = 2) { return detail::fixed(v, decimals); }

}  // namespace

RecordStats record_ft(const common::SensorConfig& cfg, const std::string& out,
                      const RecordOptions& o, const std::atomic<bool>& stop,
                      const std::function<void(const RecordStats&)>& progress) {
  if (!(cfg.stream_rate_hz() > 0))
    throw UsageError(
        "record needs a live sensor: [sensor] transport = \"netft_udp\" or \"can\", "
        "not \"" +
        cfg.transport + "\"");
  auto sensor = ft::make_wrench_source(cfg);
  sensor->start();
  const common::MonotonicClock clock;
  // The first sample proves the stream before the file exists.
  ft::FtSample s;
  const auto t_wait = clock.now_ns();
  while (!sensor->rt_latest(s)) {
    if (stop.load()) return {};
    if (common::ns_to_s(clock.now_ns() - t_wait) > o.no_data_timeout_s)
      throw IoError("no F/T samples within " + fmt(o.no_data_timeout_s, 1) + " s from the " +
                    cfg.transport +
                    " sensor: is it powered and streaming, and is robocutd stopped (it holds the "
                    "stream)?");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (o.tare_samples > 0) sensor->tare(o.tare_samples);
  while (sensor->rt_next(s)) {
  }  // start with fresh samples
  log::Metadata meta;
  log::add_standard_metadata(meta);
  meta["source"] = "robocut-human record";
  meta["sensor_transport"] = cfg.transport;
  // The sensor's own clock: its sample counter at its configured rate (host receive times
  // bunch up when datagrams or frames arrive together).
  const double rate = cfg.stream_rate_hz();
  meta["time_source"] = "sensor sample counter / " + fmt(rate, 1) + " Hz, from the first sample";
  meta["sensor_rate_hz"] = fmt(rate, 3);
  meta["tare"] = o.tare_samples > 0 ? std::to_string(o.tare_samples) + " samples" : "none";
  meta["robot"] = "none (handle sensor)";
  log::SessionLogWriter w(out, meta, /*raw=*/true);
  RecordStats st;
  bool first = true;
  std::uint32_t last_seq = 0;
  std::uint64_t elapsed = 0;  // samples since the first, by the counter (32-bit wrap kept)
  auto last_progress = clock.now_ns();
  auto last_sample = clock.now_ns();
  while (!stop.load()) {
    bool any = false;
    while (sensor->rt_next(s)) {
      any = true;
      if (first) {
        first = false;
        last_seq = s.sequence;
      } else {
        const std::uint32_t step = s.sequence - last_seq;  // modulo 2^32
        if (step == 0 || step > 0x80000000U) continue;     // a repeat or a late one
        st.sequence_gaps += step - 1;
        elapsed += step;
        last_seq = s.sequence;
      }
      log::LogRecord r;
      r.t_s = static_cast<double>(elapsed) / rate;
      for (int i = 0; i < 6; ++i) {
        r.wrench[i] = s.comp[i];
        r.raw_wrench[i] = s.raw[i];
      }
      r.slice = -1;
      w.write(r);
      ++st.samples;
      st.seconds = r.t_s;
      if ((o.max_samples > 0 && st.samples >= o.max_samples) || (o.max_s > 0 && r.t_s >= o.max_s))
        break;
    }
    const auto now = clock.now_ns();
    if (any) last_sample = now;
    if ((o.max_samples > 0 && st.samples >= o.max_samples) ||
        (o.max_s > 0 && st.seconds >= o.max_s))
      break;
    if (common::ns_to_s(now - last_sample) > o.no_data_timeout_s)
      throw IoError("the F/T stream stopped after " + std::to_string(st.samples) +
                    " samples (none for " + fmt(o.no_data_timeout_s, 1) + " s); " + out +
                    " holds what came until then");
    if (progress && common::ns_to_s(now - last_progress) >= 1.0) {
      last_progress = now;
      st.rate_hz = st.seconds > 0 ? static_cast<double>(st.samples - 1) / st.seconds : 0;
      progress(st);
    }
    if (!any) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  sensor->stop();
  w.close();
  st.rate_hz = st.seconds > 0 ? static_cast<double>(st.samples - 1) / st.seconds : 0;
  return st;
}

FtTrace load_ft(const std::string& path) {
  log::SessionLogReader reader(path);
  FtTrace f;
  log::LogRecord r;
  while (reader.next(r)) {
    if (!f.t.empty() && r.t_s <= f.t.back())
      throw FormatError(path + ":" + std::to_string(reader.line_number()) + ": time " +
                        fmt(r.t_s, 6) + " s does not increase");
    f.t.push_back(r.t_s);
    f.fx.push_back(r.wrench[0]);
    f.fz.push_back(r.wrench[2]);
  }
  if (f.t.size() < 2) throw InsufficientDataError(path + ": the F/T log has no samples");
  return f;
}

double find_tap_ft(const FtTrace& ft, const TapOptions& o) {
  const std::size_t n = ft.t.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(ft.fz[i]) < o.force_n) continue;
    // Onset: where |Fz| first crossed half the threshold, interpolated.
    std::size_t b = i;
    while (b > 0 && std::abs(ft.fz[b - 1]) >= o.force_n / 2) --b;
    std::size_t e = i;
    while (e < n && std::abs(ft.fz[e]) >= o.force_n / 2) ++e;
    if (e < n && ft.t[e] - ft.t[b] <= o.max_s) {
      if (b == 0) return ft.t[0];
      const double f0 = std::abs(ft.fz[b - 1]), f1 = std::abs(ft.fz[b]);
      const double a = f1 > f0 ? (o.force_n / 2 - f0) / (f1 - f0) : 0.0;
      return ft.t[b - 1] + a * (ft.t[b] - ft.t[b - 1]);
    }
    i = e;  // a press, not a tap
  }
  throw InsufficientDataError(
      "no tap in the F/T log: expected a spike of |Fz| >= " + fmt(o.force_n, 1) +
      " N lasting at most " + fmt(o.max_s, 2) +
      " s before the first slice (docs/human-evaluation.md); or give --offset-s");
}

double find_tap_track(const Track& t, const TapOptions& o) {
  if (!t.calibrated) throw UsageError("the track is not calibrated: the tap needs metres");
  const auto& p = t.points;
  const double dt = 1.0 / t.fps;
  for (std::size_t k = 2; k + 3 < p.size(); ++k) {
    // Frames k-2, k-1 fast down, k .. k+3 still.
    if (!(p[k - 2].detected && p[k - 1].detected && p[k].detected && p[k + 1].detected &&
          p[k + 2].detected && p[k + 3].detected))
      continue;
    const double v_down = (p[k - 2].z_m - p[k - 1].z_m) / dt;
    if (v_down < o.speed_m_s) continue;
    bool still = true;
    for (std::size_t j = k; j < k + 3; ++j)
      still = still && std::abs(p[j + 1].z_m - p[j].z_m) * 1e3 < o.still_mm;
    if (!still) continue;
    const double z_rest = (p[k + 1].z_m + p[k + 2].z_m + p[k + 3].z_m) / 3.0;
    // Still descending at v_down from frame k-1 until it met the board at z_rest.
    double frac = (p[k - 1].z_m - z_rest) / (v_down * dt);
    frac = std::clamp(frac, 0.0, 1.0);
    return p[k - 1].t_s + frac * dt;
  }
  throw InsufficientDataError(
      "no tap in the video: expected the knife to come down at >= " + fmt(o.speed_m_s * 100, 1) +
      " cm/s and stop on the board (docs/human-evaluation.md); or give --offset-s");
}

HumanSession evaluate(const Track& t, const FtTrace& ft, const EvalOptions& o) {
  if (!t.calibrated) throw UsageError("evaluate needs a calibrated track (--calib)");
  if (t.detected() < 2)
    throw InsufficientDataError("no tag detected in " + t.source + " (" +
                                std::to_string(t.points.size()) + " frames): nothing to evaluate");
  HumanSession s;
  if (std::isnan(o.offset_s)) {
    s.tap_ft_s = find_tap_ft(ft, o.tap);
    s.tap_video_s = find_tap_track(t, o.tap);
    s.offset_s = s.tap_ft_s - s.tap_video_s;
    s.offset_source = "tap";
  } else {
    s.offset_s = o.offset_s;
    s.offset_source = "given";
  }
  // Detected frames on the F/T clock.
  std::vector<double> vt, vx, vz;
  for (const auto& p : t.points) {
    if (!p.detected) continue;
    vt.push_back(p.t_s + s.offset_s);
    vx.push_back(p.x_m);
    vz.push_back(p.z_m);
  }
  // Rows at the control rate over the overlap: mean force of the tick, tip interpolated.
  const double dt = 1.0 / o.rate_hz;
  const double t_begin = std::max(ft.t.front(), vt.front()),
               t_end = std::min(ft.t.back(), vt.back());
  if (!(t_end > t_begin + 1.0))
    throw InsufficientDataError("the video and the F/T log overlap by " +
                                fmt(std::max(0.0, t_end - t_begin)) +
                                " s after synchronisation (offset " + fmt(s.offset_s, 3) +
                                " s): wrong files, or a wrong --offset-s");
  struct Row {
    double t, fx, fz, x, z;
    bool tracked;
  };
  std::vector<Row> rows;
  std::size_t fi = 0, vi = 0;
  for (double tr = t_begin + dt; tr <= t_end; tr += dt) {
    Row r{tr, 0, 0, 0, 0, false};
    double sx = 0, sz = 0;
    int n = 0;
    while (fi < ft.t.size() && ft.t[fi] <= tr) {
      if (ft.t[fi] > tr - dt) {
        sx += ft.fx[fi];
        sz += ft.fz[fi];
        ++n;
      }
      ++fi;
    }
    if (n > 0) {
      r.fx = sx / n;
      r.fz = sz / n;
    } else {  // a sensor slower than the rows: the last sample
      r.fx = ft.fx[fi > 0 ? fi - 1 : 0];
      r.fz = ft.fz[fi > 0 ? fi - 1 : 0];
    }
    while (vi + 1 < vt.size() && vt[vi + 1] < tr) ++vi;
    if (vi + 1 < vt.size() && vt[vi] <= tr && vt[vi + 1] - vt[vi] <= o.max_gap_s + 1.5 / t.fps) {
      const double a = (tr - vt[vi]) / (vt[vi + 1] - vt[vi]);
      r.x = vx[vi] + a * (vx[vi + 1] - vx[vi]);
      r.z = vz[vi] + a * (vz[vi + 1] - vz[vi]);
      r.tracked = true;
    }
    rows.push_back(r);
  }
  s.rows = static_cast<int>(rows.size());
  // Contacts: pressing runs (dropouts up to 0.1 s bridged).
  std::vector<std::pair<std::size_t, std::size_t>> contacts;
  const auto bridge = static_cast<std::size_t>(std::lround(0.1 * o.rate_hz));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].fz > -o.contact_n) continue;
    if (!contacts.empty() && i - contacts.back().second <= bridge) {
      contacts.back().second = i;
    } else {
      contacts.emplace_back(i, i);
    }
  }
  // No sequencer flags a time-out here: a cut as long as the robot's slice time-out counts as one.
  learn::SliceMeter meter(o.reward, o.diameter_m, learn::SliceMeter::TimeoutFrom::kDuration);
  int index = 0;
  for (const auto& [b, e] : contacts) {
    if (b == 0) continue;
    bool tracked = true;
    double zmax = -1e9, zmin = 1e9;
    for (std::size_t i = b - 1; i <= e; ++i) {
      tracked = tracked && rows[i].tracked;
      if (rows[i].tracked) {
        zmax = std::max(zmax, rows[i].z);
        zmin = std::min(zmin, rows[i].z);
      }
    }
    if (zmax - zmin < o.min_depth_m) continue;  // the tap, or a touch
    HumanSlice hs;
    hs.index = index++;
    hs.t0_s = rows[b].t;
    if (!tracked) {
      hs.t1_s = rows[e].t;
      hs.excluded = "the tag was lost during the slice (longer than max_gap_s)";
      s.slices.push_back(hs);
      continue;
    }
    std::size_t end = b;
    while (end < e && rows[end].z > zmin + o.board_tol_m) ++end;
    hs.t1_s = rows[end].t;
    auto feed = [&](std::size_t i, common::Phase ph) {
      log::LogRecord lr;
      lr.t_s = rows[i].t;
      lr.wrench[0] = rows[i].fx;
      lr.wrench[2] = rows[i].fz;
      lr.tcp_pose[0] = rows[i].x;
      lr.tcp_pose[2] = rows[i].z;
      lr.phase = ph;
      lr.slice = ph == common::Phase::kCutting ? hs.index : -1;
      return meter.rt_add(lr);
    };
    feed(b - 1, common::Phase::kIdle);
    for (std::size_t i = b; i <= end; ++i) feed(i, common::Phase::kCutting);
    if (feed(std::min(end + 1, rows.size() - 1), common::Phase::kRetract) || meter.rt_finish()) {
      hs.m = meter.last();
      hs.measured = true;
    } else {
      hs.excluded = "no cutting rows";
    }
    s.slices.push_back(hs);
  }
  if (s.slices.empty())
    throw InsufficientDataError("no slice found: no press of Fz <= -" + fmt(o.contact_n, 1) +
                                " N that cut " + fmt(o.min_depth_m * 1e3, 1) +
                                " mm or more (is the F/T log the one of this video?)");
  return s;
}

namespace {

json slice_json(const HumanSlice& h) {
  json j = {{"slice", h.index}, {"t0_s", h.t0_s}, {"t1_s", h.t1_s}, {"measured", h.measured}};
  if (!h.measured) {
    j["excluded"] = h.excluded;
    return j;
  }
  j["time_s"] = h.m.time_s;
  j["depth_mm"] = h.m.depth_m * 1e3;
  j["energy_j"] = h.m.energy_j;
  j["work_x_j"] = h.m.work_x_j;
  j["work_z_j"] = h.m.work_z_j;
  j["r"] = h.m.reward;
  j["steps"] = h.m.steps;
  j["mean_vz_cm_s"] = h.m.mean_vz_cm_s;
  j["ce"] = h.m.ce;
  j["cr"] = h.m.cr_cm_s;
  return j;
}

double stddev(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double m = 0;
  for (double x : v) m += x / static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

json results_json(const json& previous, const HumanSession& s, const std::string& food,
                  const std::string& subject, const json& inputs, const std::string& source_note,
                  bool example) {
  json out;
  out["format"] = "robocut-human-results/1";
  out["sessions"] = json::array();
  if (previous.is_object() && previous.contains("sessions") && previous["sessions"].is_array())
    out["sessions"] = previous["sessions"];
  json sess = {{"food", food},
               {"subject", subject},
               {"inputs", inputs},
               {"offset_s", s.offset_s},
               {"offset_source", s.offset_source},
               {"rows", s.rows},
               {"slices", json::array()}};
  if (s.offset_source == "tap") {
    sess["tap_ft_s"] = s.tap_ft_s;
    sess["tap_video_s"] = s.tap_video_s;
  }
  for (const auto& h : s.slices) sess["slices"].push_back(slice_json(h));
  out["sessions"].push_back(sess);
  out["source"] = source_note;
  out["example"] = example || (previous.is_object() && previous.value("example", false));
  // Pool every measured slice per food (all of them: people do not converge like the learner).
  std::map<std::string, std::vector<json>> by_food;
  std::map<std::string, std::set<std::string>> subjects;
  for (const auto& se : out["sessions"]) {
    const std::string f = se.value("food", "");
    subjects[f].insert(se.value("subject", ""));
    for (const auto& sl : se["slices"])
      if (sl.value("measured", false)) by_food[f].push_back(sl);
  }
  out["foods"] = json::object();
  for (const auto& [f, sl] : by_food) {
    std::vector<double> r, ce, cr;
    double v = 0, e = 0;
    for (const auto& x : sl) {
      r.push_back(x["r"]);
      ce.push_back(x["ce"]);
      cr.push_back(x["cr"]);
      v += x["mean_vz_cm_s"].get<double>() / static_cast<double>(sl.size());
      e += x["energy_j"].get<double>() / static_cast<double>(sl.size());
    }
    auto mean = [](const std::vector<double>& x) {
      double m = 0;
      for (double y : x) m += y / static_cast<double>(x.size());
      return m;
    };
    out["foods"][f] = {{"r", mean(r)},
                       {"r_std", stddev(r)},
                       {"ce", e > 0 ? v / e : 0.0},
                       {"ce_std", stddev(ce)},
                       {"cr", mean(cr)},
                       {"cr_std", stddev(cr)},
                       {"slices", sl.size()},
                       {"subjects", subjects[f].size()}};
  }
  return out;
}

}  // namespace robocut::human
