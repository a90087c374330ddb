#include "intensity_loop_closure/sim/lidar_simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "intensity_loop_closure/sim/sim_surface.h"

namespace ilc {

void SimScan::resize(int r, int c) {
  rows = r;
  cols = c;
  const std::size_t n = static_cast<std::size_t>(r) * static_cast<std::size_t>(c);
  x.assign(n, 0.0f);
  y.assign(n, 0.0f);
  z.assign(n, 0.0f);
  range.assign(n, 0.0f);
  intensity.assign(n, 0.0f);
  reflectivity.assign(n, 0);
  ambient.assign(n, 0);
  time.assign(n, 0.0f);
  valid.assign(n, 0);
  surface.assign(n, 255);
}

std::size_t SimScan::validCount() const {
  return static_cast<std::size_t>(std::count(valid.begin(), valid.end(), uint8_t{1}));
}

PointView SimScan::view() const {
  PointView v;
  v.size = size();
  v.x = x.data();
  v.y = y.data();
  v.z = z.data();
  v.intensity = intensity.data();
  v.valid = valid.data();
  v.time = time.empty() ? nullptr : time.data();
  v.height = static_cast<uint32_t>(rows);
  v.width = static_cast<uint32_t>(cols);
  return v;
}

LidarSimulator::LidarSimulator(const RayCaster& caster, LidarConfig lidar, SimulatorConfig config)
    : caster_(caster), lidar_(std::move(lidar)), config_(config) {
  const std::vector<std::string> errors = lidar_.validate();
  if (!errors.empty()) {
    std::string msg = "invalid LidarConfig '" + lidar_.name + "':";
    for (const auto& e : errors) msg += " " + e + ";";
    throw std::invalid_argument(msg);
  }
  const int rows = lidar_.rows(), cols = lidar_.columns;
  dirs_.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  for (int r = 0; r < rows; ++r) {
    const double el = lidar_.elevation_deg[static_cast<std::size_t>(r)] * M_PI / 180.0;
    for (int c = 0; c < cols; ++c) {
      // The column convention of panorama.h: column 0 looks back, columns run clockwise.
      const double az = M_PI * (1.0 - 2.0 * static_cast<double>(c) / static_cast<double>(cols));
      dirs_[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
            static_cast<std::size_t>(c)] =
          Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el))
              .cast<float>();
    }
  }
  // Fixed per-beam errors: a property of the unit, drawn once from the seed.
  SimRng rng(config_.seed * 0x2545F4914F6CDD1DULL + 17U);
  gain_.assign(static_cast<std::size_t>(rows), 1.0);
  offset_.assign(static_cast<std::size_t>(rows), 0.0);
  for (int r = 0; r < rows; ++r) {
    gain_[static_cast<std::size_t>(r)] =
        std::max(0.05, 1.0 + lidar_.intensity.beam_gain_sigma * rng.normal());
    offset_[static_cast<std::size_t>(r)] = lidar_.intensity.beam_offset_sigma * rng.normal();
  }
  config_.sun_direction.normalize();
}

SimScan LidarSimulator::scan(const PoseFunction& pose_at, double stamp, uint64_t index) const {
  SimScan out;
  scan(pose_at, stamp, index, out);
  return out;
}

void LidarSimulator::scan(const PoseFunction& pose_at, double stamp, uint64_t scan_index,
                          SimScan& out) const {
  const int rows = lidar_.rows(), cols = lidar_.columns;
  out.resize(rows, cols);
  out.stamp = stamp;
  out.pose = pose_at(stamp);
  const SimWorld& world = caster_.world();
  const IntensityModel& im = lidar_.intensity;
  const bool ouster = lidar_.family == LidarFamily::kOuster;
  const double dt = lidar_.columnPeriod();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float lz = static_cast<float>(lidar_.lidar_origin_z);
  const float max_range = static_cast<float>(lidar_.max_range);
  SimRng rng(
      hash3(static_cast<int64_t>(config_.seed), static_cast<int64_t>(scan_index), 0xC0FFEEU));
  const bool noise = config_.noise;
  Eigen::Isometry3d pose = out.pose;
  for (int m = 0; m < cols; ++m) {
    const double t_col = static_cast<double>(m) * dt;
    if (config_.motion_distortion && m > 0) pose = pose_at(stamp + t_col);
    const Eigen::Matrix3f rot = pose.rotation().cast<float>();
    const Eigen::Vector3f origin =
        (pose * Eigen::Vector3d(0.0, 0.0, lidar_.lidar_origin_z)).cast<float>();
    for (int r = 0; r < rows; ++r) {
      int col = m;
      double t_pix = t_col;
      if (ouster) {
        if (!lidar_.pixel_shift.empty())
          col = (m + lidar_.pixel_shift[static_cast<std::size_t>(r)]) % cols;
      } else {
        t_pix += 1e-6 * lidar_.firing_offset_us[static_cast<std::size_t>(r)];
      }
      const std::size_t i = out.index(r, col);
      // Without motion distortion the scan is cast from one pose, as if measured at one
      // instant: its points carry that instant, so that deskewing leaves them where they are.
      out.time[i] = config_.motion_distortion ? static_cast<float>(t_pix) : 0.0f;
      out.x[i] = out.y[i] = out.z[i] = nan;
      const Eigen::Vector3f dir_sensor = dirs_[i];
      const Eigen::Vector3f dir = rot * dir_sensor;
      const RayHit hit = caster_.cast(origin, dir, max_range + 1.0f);
      if (!hit.hit()) {
        if (ouster) {  // sky: faint background above the horizon
          const double sky = dir.z() > 0.0f ? 0.35 * config_.skylight : 0.1 * config_.skylight;
          out.ambient[i] = static_cast<uint16_t>(std::min(
              65535.0, std::max(0.0, sky + (noise ? std::sqrt(sky) * rng.normal() : 0.0))));
        }
        continue;
      }
      const SurfaceResponse s = shadeHit(world, hit, dir);
      out.surface[i] = static_cast<uint8_t>(s.kind);
      if (ouster) {
        const double sunlit = std::max(0.0f, hit.normal.dot(config_.sun_direction));
        const double amb = std::min(1.0, static_cast<double>(s.beta)) *
                           (config_.skylight + config_.sunlight * sunlit);
        out.ambient[i] = static_cast<uint16_t>(std::min(
            65535.0, std::max(0.0, amb + (noise ? std::sqrt(amb + 1.0) * rng.normal() : 0.0))));
      }
      if (s.no_return) continue;
      const double range_true = static_cast<double>(hit.t + s.extra_range);
      if (range_true < lidar_.min_range || range_true > lidar_.max_range) continue;
      const double expected = expectedSignal(im, s.beta, s.cos_incidence, range_true, s.retro);
      const double gain = gain_[static_cast<std::size_t>(r)];
      double signal = expected * gain;
      if (noise) {
        const double sd = std::sqrt(im.shot_noise * signal + im.dark_noise * im.dark_noise);
        signal += sd * rng.normal();
      }
      if (signal < im.detection_threshold) continue;  // too weak to be detected
      double range = range_true;
      if (noise) range += lidar_.range_noise * rng.normal();
      range = std::round(range / lidar_.range_resolution) * lidar_.range_resolution;
      if (range < lidar_.min_range) continue;
      const Eigen::Vector3f p = dir_sensor * static_cast<float>(range);
      out.x[i] = p.x();
      out.y[i] = p.y();
      out.z[i] = p.z() + lz;
      out.range[i] = static_cast<float>(range);
      out.intensity[i] =
          static_cast<float>(quantiseSignal(im, signal + offset_[static_cast<std::size_t>(r)]));
      if (ouster && lidar_.reflectivity_channel) {
        // Range-compensated: the measured signal over the signal of a white diffuse target.
        const double white = expectedSignal(im, 1.0, 1.0, range_true, false);
        out.reflectivity[i] = ousterReflectivity(signal / (white * gain));
      }
      out.valid[i] = 1;
    }
  }
}

}  // namespace ilc
