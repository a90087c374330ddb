// Time to build a panorama from an OS1-64-sized cloud (64 x 1024 = 65,536 points) on each
// projection path: projection alone and the whole build (row filling and intensity mapping);
// to deskew such a cloud (driver times) and a KITTI scan (times from the azimuth); and to add a
// VLP-16 scan to a local map of eight and render the map's 64-row panorama.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "intensity_loop_closure/image/deskew.h"
#include "intensity_loop_closure/image/local_map.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/image/spherical_projection.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "test_data.h"

namespace {

using ilc::PointBuffer;

/// A street-like organised scan of @p rows beams over +-@p fov_deg: ground plane, walls 8-30 m
/// away, @p no_return of the pixels without a return; intensities from @p intensity_offset, up to
/// @p intensity_scale more.
PointBuffer streetScan(int rows, int cols, float fov_deg, float no_return, float intensity_offset,
                       float intensity_scale) {
  PointBuffer b;
  b.resize(static_cast<std::size_t>(rows * cols), true, false);
  b.height = static_cast<uint32_t>(rows);
  b.width = static_cast<uint32_t>(cols);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float deg = ilc::kPi / 180.0f;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::size_t i = static_cast<std::size_t>(r * cols + c);
      const float el = ilc::rowToElevation(r, fov_deg * deg, fov_deg * deg, rows);
      const float az = ilc::columnToAzimuth(c, cols) + 0.0005f * (u(rng) - 0.5f);
      float range = 8.0f + 22.0f * std::fabs(std::sin(3.0f * az));
      if (el < -0.05f) range = std::min(range, 1.8f / std::sin(-el));
      b.x[i] = range * std::cos(el) * std::cos(az);
      b.y[i] = range * std::cos(el) * std::sin(az);
      b.z[i] = range * std::sin(el);
      b.intensity[i] = intensity_offset + intensity_scale * u(rng) * u(rng);
      b.ring[i] = static_cast<uint16_t>(r);
      b.valid[i] = u(rng) < no_return ? 0 : 1;
    }
  }
  return b;
}

/// The OS1-64-sized scan: 64 x 1024, +-22.5 deg, 2 % no-return pixels.
PointBuffer os1Scan() { return streetScan(64, 1024, 22.5f, 0.02f, 50.0f, 2000.0f); }

ilc::ProjectionConfig os1Config(ilc::ProjectionMode mode) {
  ilc::ProjectionConfig c;
  c.mode = mode;
  c.width = 1024;
  c.height = 64;
  c.fov_up_deg = 22.5;
  c.fov_down_deg = 22.5;
  c.ring_order = ilc::RingOrder::kTopToBottom;
  return c;
}

PointBuffer forMode(ilc::ProjectionMode mode) {
  PointBuffer b = os1Scan();
  if (mode != ilc::ProjectionMode::kOrganised) {
    b.height = 1;
    b.width = static_cast<uint32_t>(b.size());
  }
  if (mode == ilc::ProjectionMode::kSpherical) b.ring.clear();
  return b;
}

void projectOnly(benchmark::State& state, ilc::ProjectionMode mode) {
  const PointBuffer b = forMode(mode);
  const ilc::PointView v = b.view();
  const ilc::ProjectionConfig c = os1Config(mode);
  ilc::Panorama pano;
  for (auto _ : state) {
    ilc::resetPanorama(pano, 64, 1024, mode != ilc::ProjectionMode::kOrganised);
    if (mode == ilc::ProjectionMode::kOrganised) ilc::projectOrganised(v, c, pano);
    if (mode == ilc::ProjectionMode::kRing) ilc::projectRing(v, c, pano);
    if (mode == ilc::ProjectionMode::kSpherical) ilc::projectSpherical(v, c, pano);
    benchmark::DoNotOptimize(pano.mask.data);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(b.size()));
}

void fullBuild(benchmark::State& state, ilc::ProjectionMode mode) {
  const PointBuffer b = forMode(mode);
  const ilc::PanoramaBuilder builder(os1Config(mode));
  ilc::Panorama pano;
  for (auto _ : state) {
    builder.build(b.view(), pano);
    benchmark::DoNotOptimize(pano.intensity.data);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(b.size()));
}

void kittiBuild(benchmark::State& state) {
  if (ilc::test::sharedDataDir().empty()) {
    state.SkipWithError("shared data not found");
    return;
  }
  const PointBuffer b = ilc::test::loadKittiScan(0);
  const ilc::PanoramaBuilder builder(ilc::test::sensorPreset("hdl64e"));
  ilc::Panorama pano;
  for (auto _ : state) {
    builder.build(b.view(), pano);
    benchmark::DoNotOptimize(pano.intensity.data);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(b.size()));
}

/// Deskewing at 10 m/s turning at 0.5 rad/s: an OS1-64 cloud with ouster_ros column times, and
/// KITTI scan 0 (124,668 points) with times from the azimuth.
ilc::SweepMotion turning() {
  ilc::SweepMotion m;
  m.linear = Eigen::Vector3d(10.0, 0.0, 0.0);
  m.angular = Eigen::Vector3d(0.0, 0.0, 0.5);
  return m;
}

void runDeskew(benchmark::State& state, const PointBuffer& b) {
  const ilc::DeskewConfig config;
  ilc::DeskewedScan d;  // its arrays reused, as the nodelet and ilc evaluate do
  for (auto _ : state) {
    ilc::deskew(b.view(), turning(), config, d);
    benchmark::DoNotOptimize(d.view.x);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(b.size()));
}

void deskewOs1(benchmark::State& state) {
  PointBuffer b = os1Scan();
  b.time.resize(b.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    b.time[i] = static_cast<float>(i % 1024) * 0.1f / 1024.0f;  // column times, as ouster_ros
  }
  runDeskew(state, b);
}

void deskewKitti(benchmark::State& state) {
  if (ilc::test::sharedDataDir().empty()) {
    state.SkipWithError("shared data not found");
    return;
  }
  runDeskew(state, ilc::test::loadKittiScan(0));
}

BENCHMARK_CAPTURE(projectOnly, organised, ilc::ProjectionMode::kOrganised)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(projectOnly, ring, ilc::ProjectionMode::kRing)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(projectOnly, spherical, ilc::ProjectionMode::kSpherical)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(fullBuild, organised, ilc::ProjectionMode::kOrganised)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(fullBuild, ring, ilc::ProjectionMode::kRing)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(fullBuild, spherical, ilc::ProjectionMode::kSpherical)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(kittiBuild)->Unit(benchmark::kMillisecond);
/// A VLP-16 scan (16 x 1800, +-15 deg) of the same street, and the local map of its preset
/// (eight scans) at 1 m from scan to scan: one add() and one render() per iteration.
void localMapVlp16(benchmark::State& state) {
  // As the VLP-16 driver gives it: unorganised (1800 columns, 16 beams, 5 % no return).
  PointBuffer b = streetScan(16, 1800, 15.0f, 0.05f, 0.0f, 255.0f);
  b.height = 1;
  b.width = static_cast<uint32_t>(b.size());
  const ilc::SensorPreset preset = ilc::loadSensorPreset("vlp16");
  ilc::LocalMap map(preset.local_map, preset.projection);
  ilc::Panorama pano;
  double t = 0.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < preset.local_map.scans - 1; ++i, t += 0.1) {
    pose.translation().x() += 1.0;
    map.add(b.view(), t, pose);
  }
  for (auto _ : state) {
    pose.translation().x() += 1.0;
    map.add(b.view(), t, pose);
    t += 0.1;
    map.render(pano);
    benchmark::DoNotOptimize(pano.intensity.data);
  }
  state.counters["map_points"] = static_cast<double>(map.points());
  state.counters["map_MB"] = static_cast<double>(map.bytes()) / 1e6;
}

BENCHMARK(deskewOs1)->Unit(benchmark::kMillisecond);
BENCHMARK(deskewKitti)->Unit(benchmark::kMillisecond);
BENCHMARK(localMapVlp16)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
