#include "intensity_loop_closure/sim/lidar_model.h"

#include "intensity_loop_closure/io/config_yaml.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace ilc {
namespace {

std::string normalisedName(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return name;
}

std::vector<int> repeatShift(int rows, std::initializer_list<int> pattern) {
  std::vector<int> out;
  const std::vector<int> p(pattern);
  for (int r = 0; r < rows; ++r) out.push_back(p[static_cast<std::size_t>(r) % p.size()]);
  return out;
}

LidarConfig ouster(const std::string& name) {
  LidarConfig c;
  c.name = name;
  c.family = LidarFamily::kOuster;
  c.columns = 1024;
  c.rate_hz = 10.0;
  c.frame_id = "os_sensor";
  c.topic = "/os_cloud_node/points";
  c.intensity.bits = 16;
  c.range_resolution = 0.001;
  return c;
}

}  // namespace

std::vector<std::string> lidarPresetNames() {
  return {"os1-32", "os1-64", "os1-128", "os0-128", "os2-128", "hdl64e", "vlp16"};
}

namespace {

/// The preset without its beams.
LidarConfig presetWithoutBeams(const std::string& raw_name) {
  const std::string name = normalisedName(raw_name);
  if (name == "os1-32" || name == "os1-64" || name == "os1-128") {
    LidarConfig c = ouster(name);
    // OS1-32 and OS1-64 (uniform beams at 1024 columns) stagger their beams in the same 4-beam
    // pattern.
    c.pixel_shift = name == "os1-128" ? repeatShift(128, {24, 16, 8, 0})
                                      : repeatShift(name == "os1-32" ? 32 : 64, {18, 12, 6, 0});
    c.lidar_origin_z = 0.03618;
    c.min_range = 0.5;
    c.max_range = 120.0;
    c.range_noise = 0.02;
    c.intensity.signal_scale = 1.4e5;
    c.intensity.near_range = 20.0;
    return c;
  }
  if (name == "os0-128") {
    LidarConfig c = ouster(name);
    c.pixel_shift = repeatShift(128, {24, 16, 8, 0});
    c.lidar_origin_z = 0.03618;
    c.min_range = 0.3;
    c.max_range = 50.0;
    c.range_noise = 0.015;
    c.intensity.signal_scale = 4.0e4;
    c.intensity.near_range = 10.0;
    return c;
  }
  if (name == "os2-128") {
    LidarConfig c = ouster(name);
    c.pixel_shift = repeatShift(128, {12, 8, 4, 0});
    c.lidar_origin_z = 0.078296;
    c.min_range = 0.8;
    c.max_range = 240.0;
    c.range_noise = 0.025;
    c.intensity.signal_scale = 3.8e5;
    c.intensity.near_range = 30.0;
    return c;
  }
  if (name == "hdl64e" || name == "hdl-64e" || name == "kitti") {
    LidarConfig c;
    c.name = "hdl64e";
    c.family = LidarFamily::kVelodyne;
    c.columns = 2080;  // ~1.33 million points per second at 10 Hz
    c.rate_hz = 10.0;
    c.min_range = 1.0;
    c.max_range = 120.0;
    c.range_noise = 0.02;
    c.range_resolution = 0.002;
    c.intensity.bits = 8;
    // Intensity ~ flat up to ~25 m and 1/rho^2 beyond, as KITTI's reflectance is.
    c.intensity.near_range = 25.0;
    c.intensity.signal_scale = 230.0 * 25.0 * 25.0;
    c.intensity.shot_noise = 3.0;
    c.intensity.dark_noise = 2.0;
    c.intensity.detection_threshold = 0.5;
    c.intensity.response_exponent = 0.35;
    // Older sensor: per-laser gain and offset errors (the paper's explanation of KITTI).
    c.intensity.beam_gain_sigma = 0.25;
    c.intensity.beam_offset_sigma = 6.0;
    // The upper and the lower block fire together, one laser of each every ~1.5 us.
    for (int k = 0; k < 32; ++k) {
      c.firing_order.push_back(k);
      c.firing_order.push_back(k + 32);
    }
    for (int r = 0; r < 64; ++r) c.firing_offset_us.push_back(1.5 * static_cast<double>(r % 32));
    c.frame_id = "velodyne";
    c.topic = "/velodyne_points";
    return c;
  }
  if (name == "vlp16" || name == "vlp-16") {
    LidarConfig c;
    c.name = "vlp16";
    c.family = LidarFamily::kVelodyne;
    c.columns = 1800;  // 0.2 degrees at 600 rpm
    c.rate_hz = 10.0;
    c.min_range = 0.5;
    c.max_range = 100.0;
    c.range_noise = 0.03;
    c.range_resolution = 0.002;
    c.intensity.bits = 8;
    // The VLP-16 reports calibrated reflectivity: range-compensated over its whole range.
    c.intensity.near_range = 100.0;
    c.intensity.signal_scale = 100.0 * 100.0 * 100.0;
    c.intensity.shot_noise = 1.0;
    c.intensity.dark_noise = 1.0;
    c.intensity.detection_threshold = 0.5;
    c.intensity.beam_gain_sigma = 0.05;
    c.intensity.beam_offset_sigma = 2.0;
    // Laser ids 0..15 fire 2.304 us apart with elevations -15, 1, -13, 3, ... (row 0 = +15).
    for (int id = 0; id < 16; ++id) {
      const int elevation = id % 2 == 0 ? -15 + id : id;  // degrees
      const int row = (15 - elevation) / 2;
      c.firing_order.push_back(row);
    }
    c.firing_offset_us.assign(16, 0.0);
    for (int id = 0; id < 16; ++id) {
      c.firing_offset_us[static_cast<std::size_t>(c.firing_order[static_cast<std::size_t>(id)])] =
          2.304 * static_cast<double>(id);
    }
    c.frame_id = "velodyne";
    c.topic = "/velodyne_points";
    return c;
  }
  std::string known;
  for (const auto& n : lidarPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown simulated sensor '" + raw_name + "' (known: " + known + ")");
}

}  // namespace

LidarConfig lidarPreset(const std::string& name) {
  LidarConfig c = presetWithoutBeams(name);
  // The beam table is the sensor preset's (config/sensors/<name>.yaml), the same file the
  // projection of real scans of this sensor reads.
  c.elevation_deg = loadSensorPreset(c.name).beam_elevation_deg;
  // The destaggering (Ouster) or firing (Velodyne) table has one entry per beam.
  const std::size_t rows =
      c.family == LidarFamily::kOuster ? c.pixel_shift.size() : c.firing_order.size();
  if (c.elevation_deg.size() != rows) {
    throw std::invalid_argument("simulated sensor '" + c.name + "' has " + std::to_string(rows) +
                                " beams; its preset's beam table gives " +
                                std::to_string(c.elevation_deg.size()));
  }
  return c;
}

std::vector<std::string> LidarConfig::validate() const {
  std::vector<std::string> e;
  const int n = rows();
  if (n < 1 || n > 512)
    e.push_back("elevation_deg has " + std::to_string(n) + " beams; allowed 1..512");
  for (int r = 1; r < n; ++r) {
    if (!(elevation_deg[static_cast<std::size_t>(r)] <
          elevation_deg[static_cast<std::size_t>(r - 1)])) {
      e.push_back("elevation_deg must decrease from row 0 (top); row " + std::to_string(r) +
                  " does not");
      break;
    }
  }
  for (const double el : elevation_deg) {
    if (!(std::fabs(el) < 90.0)) {
      e.push_back("elevation_deg holds " + std::to_string(el) + "; allowed (-90, 90)");
      break;
    }
  }
  if (columns < 16 || columns > 8192)
    e.push_back("columns = " + std::to_string(columns) + "; allowed 16..8192");
  if (!(rate_hz >= 1.0 && rate_hz <= 50.0))
    e.push_back("rate_hz = " + std::to_string(rate_hz) + "; allowed 1..50");
  if (!(min_range >= 0.0 && min_range < max_range)) {
    e.push_back("min_range = " + std::to_string(min_range) + " m must be >= 0 and below max_range");
  }
  if (!(max_range > 0.0 && max_range <= 1000.0)) {
    e.push_back("max_range = " + std::to_string(max_range) + " m; allowed (0, 1000]");
  }
  if (!(range_noise >= 0.0 && range_noise < 1.0))
    e.push_back("range_noise = " + std::to_string(range_noise) + " m; allowed [0, 1)");
  if (!(range_resolution > 0.0 && range_resolution <= 0.1)) {
    e.push_back("range_resolution = " + std::to_string(range_resolution) + " m; allowed (0, 0.1]");
  }
  const IntensityModel& m = intensity;
  if (m.bits != 8 && m.bits != 16)
    e.push_back("intensity.bits = " + std::to_string(m.bits) + "; allowed 8 or 16");
  if (!(m.signal_scale > 0.0)) e.push_back("intensity.signal_scale must be > 0");
  if (!(m.near_range >= 0.0)) e.push_back("intensity.near_range must be >= 0");
  if (!(m.attenuation >= 0.0 && m.attenuation < 1.0))
    e.push_back("intensity.attenuation must be in [0, 1) 1/m");
  if (!(m.shot_noise >= 0.0) || !(m.dark_noise >= 0.0))
    e.push_back("intensity noise terms must be >= 0");
  if (!(m.beam_gain_sigma >= 0.0 && m.beam_gain_sigma < 1.0))
    e.push_back("intensity.beam_gain_sigma must be in [0, 1)");
  if (!(m.beam_offset_sigma >= 0.0)) e.push_back("intensity.beam_offset_sigma must be >= 0");
  if (!(m.response_exponent > 0.0 && m.response_exponent <= 2.0))
    e.push_back("intensity.response_exponent must be in (0, 2]");
  if (!pixel_shift.empty() && static_cast<int>(pixel_shift.size()) != n) {
    e.push_back("pixel_shift has " + std::to_string(pixel_shift.size()) + " entries for " +
                std::to_string(n) + " rows");
  }
  for (const int s : pixel_shift) {
    if (s < 0 || s >= columns) {
      e.push_back("pixel_shift holds " + std::to_string(s) + "; allowed 0..columns-1");
      break;
    }
  }
  if (family == LidarFamily::kVelodyne) {
    std::vector<int> seen(static_cast<std::size_t>(std::max(n, 0)), 0);
    bool ok = static_cast<int>(firing_order.size()) == n;
    for (const int r : firing_order) {
      if (r < 0 || r >= n || seen[static_cast<std::size_t>(r)]++ != 0) ok = false;
    }
    if (!ok) e.push_back("firing_order must list every row exactly once");
    if (static_cast<int>(firing_offset_us.size()) != n)
      e.push_back("firing_offset_us must have one entry per row");
  }
  if (frame_id.empty()) e.push_back("frame_id must not be empty");
  return e;
}

double expectedSignal(const IntensityModel& m, double beta, double cos_incidence, double range,
                      bool retro) {
  const double c = std::min(std::max(cos_incidence, 0.0), 1.0);
  const double g = retro ? std::pow(c, m.retro_exponent) : c;
  const double r = std::max(range, m.near_range);
  const double r_eff = std::max(r, 1e-3);
  const double reflected = m.response_exponent == 1.0
                               ? beta * g
                               : std::pow(std::max(beta * g, 0.0), m.response_exponent);
  return m.signal_scale * reflected * std::exp(-2.0 * m.attenuation * range) / (r_eff * r_eff);
}

double noisySignal(const IntensityModel& m, double expected, double gain, double offset,
                   SimRng& rng) {
  const double s = std::max(expected * gain, 0.0);
  const double sd = std::sqrt(m.shot_noise * s + m.dark_noise * m.dark_noise);
  return s + offset + sd * rng.normal();
}

double quantiseSignal(const IntensityModel& m, double signal) {
  return std::min(std::max(std::round(signal), 0.0), m.fullScale());
}

uint16_t ousterReflectivity(double effective_beta) {
  const double v = 100.0 * effective_beta;
  if (!(v > 0.0)) return 0;
  if (v <= 100.0) return static_cast<uint16_t>(std::lround(v));
  const double r = 101.0 + 51.0 * std::log2(v / 100.0);
  return static_cast<uint16_t>(std::min(255L, std::lround(r)));
}

}  // namespace ilc
