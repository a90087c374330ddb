// Time to build a panorama from an OS1-64-sized cloud (64 x 1024 = 65,536 points) on each
// projection path: projection alone and the whole build (row filling and intensity mapping);
// and to deskew such a cloud (driver times) and a KITTI scan (times from the azimuth).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "intensity_loop_closure/image/deskew.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/image/spherical_projection.h"
#include "test_data.h"

namespace {

using ilc::PointBuffer;

/// A street-like OS1-64 scan: ground plane, walls 8-30 m away, 2 % no-return pixels.
PointBuffer os1Scan() {
  constexpr int kRows = 64, kCols = 1024;
  PointBuffer b;
  b.resize(kRows * kCols, true, false);
  b.height = kRows;
  b.width = kCols;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float deg = ilc::kPi / 180.0f;
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      const std::size_t i = static_cast<std::size_t>(r * kCols + c);
      const float el = ilc::rowToElevation(r, 22.5f * deg, 22.5f * deg, kRows);
      const float az = ilc::columnToAzimuth(c, kCols) + 0.0005f * (u(rng) - 0.5f);
      float range = 8.0f + 22.0f * std::fabs(std::sin(3.0f * az));
      if (el < -0.05f) range = std::min(range, 1.8f / std::sin(-el));
      b.x[i] = range * std::cos(el) * std::cos(az);
      b.y[i] = range * std::cos(el) * std::sin(az);
      b.z[i] = range * std::sin(el);
      b.intensity[i] = 50.0f + 2000.0f * u(rng) * u(rng);
      b.ring[i] = static_cast<uint16_t>(r);
      b.valid[i] = u(rng) < 0.02f ? 0 : 1;
    }
  }
  return b;
}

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
BENCHMARK(deskewOs1)->Unit(benchmark::kMillisecond);
BENCHMARK(deskewKitti)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
