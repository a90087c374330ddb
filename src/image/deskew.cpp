#include "intensity_loop_closure/image/deskew.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ilc {
namespace {

Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

/// The left Jacobian of SO(3) at @p w: the exponential of the twist (w, v) is (exp(w), V v).
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = hat(w);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

double wrapDegrees360(double a) {
  a = std::fmod(a, 360.0);
  return a < 0.0 ? a + 360.0 : a;
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

SweepMotion SweepMotion::between(const Eigen::Isometry3d& a, double t_a, const Eigen::Isometry3d& b,
                                 double t_b) {
  const double dt = t_b - t_a;
  if (!(std::abs(dt) > 1e-9)) {
    throw std::invalid_argument("SweepMotion::between needs two different times");
  }
  const Eigen::Isometry3d d = a.inverse() * b;
  const Eigen::AngleAxisd aa(d.rotation());
  Eigen::Vector3d w = aa.axis() * aa.angle();
  if (!w.allFinite()) w.setZero();
  const Eigen::Vector3d v = leftJacobian(w).inverse() * d.translation();
  SweepMotion m;
  m.linear = v / dt;
  m.angular = w / dt;
  return m;
}

Eigen::Isometry3d SweepMotion::displacement(double dt) const {
  const Eigen::Vector3d w = angular * dt;
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  const double theta = w.norm();
  if (theta > 0.0) out.linear() = Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
  out.translation() = leftJacobian(w) * (linear * dt);
  return out;
}

std::vector<std::string> DeskewConfig::validate() const {
  std::vector<std::string> problems;
  if (!(sweep_period > 0.0 && sweep_period <= 1.0))
    problems.push_back("deskew.sweep_period must be in (0, 1] s");
  if (!(max_speed > 0.0)) problems.push_back("deskew.max_speed must be > 0 m/s");
  if (!(max_turn_rate_deg > 0.0)) problems.push_back("deskew.max_turn_rate_deg must be > 0");
  if (!std::isfinite(start_azimuth_deg) || !std::isfinite(stamp_azimuth_deg))
    problems.push_back("deskew.start_azimuth_deg and stamp_azimuth_deg must be finite");
  return problems;
}

std::string toString(DeskewOutcome outcome) {
  switch (outcome) {
    case DeskewOutcome::kApplied:
      return "applied";
    case DeskewOutcome::kDisabled:
      return "disabled";
    case DeskewOutcome::kNoMotion:
      return "no_motion";
    case DeskewOutcome::kNoTimes:
      return "no_times";
    case DeskewOutcome::kBadMotion:
      return "bad_motion";
  }
  return "unknown";
}

namespace {

/// Fraction of the sweep (0 at its start) at which a clockwise or counter-clockwise sensor faces
/// azimuth @p az_deg.
double sweepFraction(double az_deg, const DeskewConfig& c) {
  const double d = c.clockwise ? c.start_azimuth_deg - az_deg : az_deg - c.start_azimuth_deg;
  return wrapDegrees360(d) / 360.0;
}

/// Seconds from the stamp to the start of the sweep, for azimuth-derived times.
double azimuthStartOffset(const DeskewConfig& c) {
  return -sweepFraction(c.stamp_azimuth_deg, c) * c.sweep_period;
}

bool finitePoint(const PointView& s, std::size_t i) {
  return std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && std::isfinite(s.z[i]);
}

/// The earliest finite driver time of @p scan (infinity when it has none).
float earliestTime(const PointView& scan) {
  float earliest = std::numeric_limits<float>::infinity();
  if (scan.time == nullptr) return earliest;
  for (std::size_t i = 0; i < scan.size; ++i) {
    if (std::isfinite(scan.time[i])) earliest = std::min(earliest, scan.time[i]);
  }
  return earliest;
}

}  // namespace

std::vector<float> pointTimes(const PointView& scan, const DeskewConfig& config,
                              bool* from_azimuth) {
  if (from_azimuth != nullptr) *from_azimuth = false;
  std::vector<float> times;
  if (const float earliest = earliestTime(scan); std::isfinite(earliest)) {
    times.assign(scan.time, scan.time + scan.size);
    for (float& t : times) {
      if (!std::isfinite(t)) t = earliest;
    }
    return times;
  }
  if (!config.azimuth_times) return times;
  if (from_azimuth != nullptr) *from_azimuth = true;
  const double start = azimuthStartOffset(config);
  times.assign(scan.size, static_cast<float>(start));
  for (std::size_t i = 0; i < scan.size; ++i) {
    if (!finitePoint(scan, i)) continue;
    const double az =
        std::atan2(static_cast<double>(scan.y[i]), static_cast<double>(scan.x[i])) * 180.0 / M_PI;
    times[i] = static_cast<float>(start + sweepFraction(az, config) * config.sweep_period);
  }
  return times;
}

double sweepReferenceOffset(const PointView& scan, const DeskewConfig& config) {
  if (const float earliest = earliestTime(scan); std::isfinite(earliest)) return earliest;
  return config.azimuth_times ? azimuthStartOffset(config) : 0.0;
}

DeskewedScan deskew(const PointView& scan, const std::optional<SweepMotion>& motion,
                    const DeskewConfig& config) {
  DeskewedScan out;
  deskew(scan, motion, config, out);
  return out;
}

void deskew(const PointView& scan, const std::optional<SweepMotion>& motion,
            const DeskewConfig& config, DeskewedScan& out) {
  out.view = scan;
  out.times_from_azimuth = false;
  out.span = 0.0;
  out.max_shift = 0.0;
  // The driver's time range, in one pass (NaN times fail both comparisons and are skipped).
  float t_lo = std::numeric_limits<float>::infinity(), t_hi = -t_lo;
  if (scan.time != nullptr) {
    for (std::size_t i = 0; i < scan.size; ++i) {
      const float t = scan.time[i];
      t_lo = t < t_lo ? t : t_lo;
      t_hi = t > t_hi ? t : t_hi;
    }
  }
  const bool driver_times = std::isfinite(t_lo) && std::isfinite(t_hi);
  // The start of the sweep when the driver gives the times, deskewed or not; azimuth times
  // move the stamp only with the points (a scan left as measured keeps the cloud's stamp).
  out.reference_offset = driver_times ? t_lo : 0.0;
  if (!config.enabled) {
    out.outcome = DeskewOutcome::kDisabled;
    return;
  }
  if (!motion) {
    out.outcome = DeskewOutcome::kNoMotion;
    return;
  }
  if (!finite(motion->linear) || !finite(motion->angular) ||
      motion->linear.norm() > config.max_speed ||
      motion->angular.norm() > config.max_turn_rate_deg * M_PI / 180.0) {
    out.outcome = DeskewOutcome::kBadMotion;
    return;
  }
  if (!driver_times) out.reference_offset = sweepReferenceOffset(scan, config);
  // The driver's times as they are (no copy), else those from the azimuth.
  std::vector<float> computed;
  const float* times = scan.time;
  if (!driver_times) {
    computed = pointTimes(scan, config, &out.times_from_azimuth);
    if (computed.empty()) {
      out.outcome = DeskewOutcome::kNoTimes;
      return;
    }
    times = computed.data();
    const auto [lo, hi] = std::minmax_element(computed.begin(), computed.end());
    t_lo = *lo;
    t_hi = *hi;
  }
  const double t0 = t_lo;
  out.span = static_cast<double>(t_hi) - t0;
  const double t_ref = out.reference_offset;

  // The motion at evenly spaced times over the span: nearest of 1024 steps is within 0.05 ms
  // of a point's own time for a 0.1 s sweep (0.8 mm at 60 km/h).
  constexpr int kSteps = 1024;
  struct Step {
    float r[9];
    float u[3];
  };
  std::vector<Step> steps(kSteps);
  for (int k = 0; k < kSteps; ++k) {
    const Eigen::Isometry3d d = motion->displacement(t0 + out.span * k / (kSteps - 1) - t_ref);
    Step& st = steps[static_cast<std::size_t>(k)];
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) st.r[3 * a + b] = static_cast<float>(d.linear()(a, b));
      st.u[a] = static_cast<float>(d.translation()(a));
    }
  }
  const float to_step = out.span > 0.0 ? static_cast<float>((kSteps - 1) / out.span) : 0.0f;
  const float first = static_cast<float>(t0);
  out.x.resize(scan.size);
  out.y.resize(scan.size);
  out.z.resize(scan.size);
  float* ox = out.x.data();
  float* oy = out.y.data();
  float* oz = out.z.data();
  float max_shift2 = 0.0f;
  for (std::size_t i = 0; i < scan.size; ++i) {
    const float px = scan.x[i], py = scan.y[i], pz = scan.z[i];
    // Points without a return or a time are kept as they are (NaN fails the range check).
    const float f = (times[i] - first) * to_step + 0.5f;
    if (!(f >= 0.0f && f < static_cast<float>(kSteps) + 0.5f) || !std::isfinite(px + py + pz)) {
      ox[i] = px;
      oy[i] = py;
      oz[i] = pz;
      continue;
    }
    const Step& st = steps[std::min(static_cast<std::size_t>(f), std::size_t{kSteps - 1})];
    const float qx = st.r[0] * px + st.r[1] * py + st.r[2] * pz + st.u[0];
    const float qy = st.r[3] * px + st.r[4] * py + st.r[5] * pz + st.u[1];
    const float qz = st.r[6] * px + st.r[7] * py + st.r[8] * pz + st.u[2];
    ox[i] = qx;
    oy[i] = qy;
    oz[i] = qz;
    if ((i & 7U) == 0U) {  // the statistic from every 8th point
      const float dx = qx - px, dy = qy - py, dz = qz - pz;
      max_shift2 = std::max(max_shift2, dx * dx + dy * dy + dz * dz);
    }
  }
  out.max_shift = std::sqrt(static_cast<double>(max_shift2));
  out.view.x = out.x.data();
  out.view.y = out.y.data();
  out.view.z = out.z.data();
  out.outcome = DeskewOutcome::kApplied;
}

}  // namespace ilc
