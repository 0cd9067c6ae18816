// Per-frame cost of the ray-cast surround renderer (sim_surround.h): the four fisheye views of
// lot1 with parked cars at 960x540 (default) and with/without 2x2 supersampling, the IPM of
// those views (for comparison), and the one-off cost of building the renderer.
#include <benchmark/benchmark.h>

#include "vipsodom/datasets/sim_surround.h"
#include "vipsodom/datasets/simulator.h"
#include "vipsodom/perception/bev_stitcher.h"

namespace {

using namespace vipsodom::datasets;

struct SurroundScene {
  LotWorld world;
  vipsodom::perception::CameraRig rig = defaultSurroundRigVehicleFrame();
  Eigen::AlignedBox2d footprint{Eigen::Vector2d(-0.979, -0.98), Eigen::Vector2d(3.896, 0.98)};
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  SurroundScene() {
    world = makeLotLayout("lot1");
    populateLot(&world, LotOptions{}, 17, {});
    const WorldSlot& slot = world.slots.at(0);
    const Eigen::Vector2d along = (slot.corners[1] - slot.corners[0]).normalized();
    const Eigen::Vector2d p = slot.entranceMid() - 3.2 * slot.inward() - 1.4 * along;
    T_w_b.translation() << p.x(), p.y(), 0.0;
    T_w_b.linear() = Eigen::AngleAxisd(std::atan2(along.y(), along.x()), Eigen::Vector3d::UnitZ())
                         .toRotationMatrix();
  }
};

const SurroundScene& scene() {
  static const SurroundScene s;
  return s;
}

// Arg: supersampling (rays per pixel = arg²).
void BM_SurroundRenderFourCameras(benchmark::State& state) {
  SurroundRenderOptions options;
  options.supersampling = static_cast<int>(state.range(0));
  const SurroundRenderer renderer(scene().world, scene().rig, scene().footprint, 0.0, options);
  std::uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(renderer.render(scene().T_w_b, ++seed));
  state.SetLabel("960x540 x4, " + std::to_string(options.supersampling) + "x" +
                 std::to_string(options.supersampling) + " rays/px");
}
BENCHMARK(BM_SurroundRenderFourCameras)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_SurroundRendererConstruction(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(SurroundRenderer(scene().world, scene().rig, scene().footprint, 0.0));
}
BENCHMARK(BM_SurroundRendererConstruction)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_SurroundRenderPlusIpm(benchmark::State& state) {
  const SurroundRenderer renderer(scene().world, scene().rig, scene().footprint, 0.0);
  vipsodom::perception::BevGeometryConfig c;
  c.center_b = scene().footprint.center();
  vipsodom::perception::BevStitcherOptions o;
  o.masked_region_b = scene().footprint;
  const vipsodom::perception::BevStitcher stitcher(renderer.rig(),
                                                   vipsodom::perception::BevGeometry(c), o);
  cv::Mat bev;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    stitcher.stitch(renderer.render(scene().T_w_b, ++seed), bev);
    benchmark::DoNotOptimize(bev.data);
  }
}
BENCHMARK(BM_SurroundRenderPlusIpm)->Unit(benchmark::kMillisecond);

}  // namespace
