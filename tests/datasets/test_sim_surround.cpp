// Tests of the ray-cast surround-view renderer (sim_surround.h): issue 5's synthetic IPM test
// (IPM of the four rendered fisheye views agrees with the world's marking layout), paint and
// boxes at the pixels the camera model projects them to, occlusion, and the resolution.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vipsodom/datasets/sim_surround.h"
#include "vipsodom/datasets/simulator.h"
#include "vipsodom/perception/bev_stitcher.h"

namespace vipsodom::datasets {
namespace {

// A lot with cars, the rig in the vehicle frame (body = vehicle frame on the ground), the car
// in the aisle 3.2 m in front of a slot row, parallel to it.
struct Scene {
  LotWorld world;
  perception::CameraRig rig = defaultSurroundRigVehicleFrame();
  // hw.prototxt vehicle outline in the vehicle frame (rear-axle origin), as the simulator.
  Eigen::AlignedBox2d footprint{Eigen::Vector2d(-0.979, -0.98), Eigen::Vector2d(3.896, 0.98)};
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();

  explicit Scene(int slot_index) {
    world = makeLotLayout("lot1");
    populateLot(&world, LotOptions{}, 17, {});
    const WorldSlot& slot = world.slots.at(slot_index);
    const Eigen::Vector2d along = (slot.corners[1] - slot.corners[0]).normalized();
    const Eigen::Vector2d p = slot.entranceMid() - 3.2 * slot.inward() - 1.4 * along;
    T_w_b.translation() << p.x(), p.y(), 0.0;
    T_w_b.linear() = Eigen::AngleAxisd(std::atan2(along.y(), along.x()), Eigen::Vector3d::UnitZ())
                         .toRotationMatrix();
  }
  perception::BevGeometry bev() const {
    perception::BevGeometryConfig c;
    c.center_b = footprint.center();
    return perception::BevGeometry(c);
  }
};

const SurroundRenderer& renderer(const Scene& scene) {
  static const SurroundRenderer r(scene.world, scene.rig, scene.footprint, 0.0);
  return r;
}

TEST(SimSurround, RigIsScaledToTheRenderResolution) {
  const Scene scene(0);
  const SurroundRenderer& r = renderer(scene);
  ASSERT_EQ(r.rig().size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.rig().camera(i).model->width(), 960);
    EXPECT_EQ(r.rig().camera(i).model->height(), 540);
    EXPECT_NEAR(r.rig().camera(i).model->intrinsics()[0],
                0.5 * scene.rig.camera(i).model->intrinsics()[0], 1e-9);
  }
  SurroundRenderOptions bad;
  bad.height_px = 600;
  EXPECT_THROW(SurroundRenderer(scene.world, scene.rig, scene.footprint, 0.0, bad),
               std::invalid_argument);
}

// Issue 5's synthetic test. The valid area: BEV pixels some camera sees (stitcher valid mask),
// outside the ego car, whose ground point is not hidden behind a box from the camera the
// stitcher takes it from (there IPM paints the box, by design).
TEST(SimSurround, IpmOfTheRenderedViewsAgreesWithTheMarkingLayout) {
  double worst = 1.0;
  for (int slot_index : {0, 14}) {
    const Scene scene(slot_index);
    const SurroundRenderer& r = renderer(scene);  // one world (lot1, seed 17), two poses
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<cv::Mat> images = r.render(scene.T_w_b, 7);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const perception::BevGeometry bev = scene.bev();
    perception::BevStitcherOptions options;
    options.masked_region_b = scene.footprint;
    const perception::BevStitcher stitcher(r.rig(), bev, options);
    cv::Mat bev_image, gray;
    stitcher.stitch(images, bev_image);
    cv::cvtColor(bev_image, gray, cv::COLOR_BGR2GRAY);
    // Paint at ≥ 40 % coverage × brightness: the grey level 40 % of the way from the floor
    // (96) to fresh paint (228).
    constexpr double kPaintFraction = 0.4;
    const double threshold = 96.0 + kPaintFraction * (228.0 - 96.0);
    long inter = 0, uni = 0, valid = 0, truth_pixels = 0;
    for (int v = 0; v < bev.height(); ++v) {
      for (int u = 0; u < bev.width(); ++u) {
        if (!stitcher.validMask().at<uint8_t>(v, u)) continue;
        const Eigen::Vector2d p_b = bev.pixelToBody(Eigen::Vector2d(u, v));
        if (scene.footprint.contains(p_b)) continue;
        const Eigen::Vector2d p_w = (scene.T_w_b * Eigen::Vector3d(p_b.x(), p_b.y(), 0)).head<2>();
        const int cam = stitcher.cameraIndexMap().at<uint8_t>(v, u);
        if (r.groundPointOccluded(cam, scene.T_w_b, p_w)) continue;
        ++valid;
        const bool truth = r.paintAt(p_w) >= kPaintFraction;
        const bool seen = gray.at<uint8_t>(v, u) >= threshold;
        truth_pixels += truth;
        inter += truth && seen;
        uni += truth || seen;
      }
    }
    ASSERT_GT(valid, 100000) << "slot " << slot_index;
    ASSERT_GT(truth_pixels, 3000) << "slot " << slot_index << ": markings in view";
    const double iou = static_cast<double>(inter) / uni;
    if (const char* dir = std::getenv("VIPSODOM_SURROUND_PNG")) {
      // Inspection aid: the four views and their IPM.
      for (std::size_t i = 0; i < images.size(); ++i)
        cv::imwrite(std::string(dir) + "/surround_" + std::to_string(slot_index) + "_" +
                        r.rig().camera(i).name + ".png",
                    images[i]);
      cv::imwrite(std::string(dir) + "/surround_" + std::to_string(slot_index) + "_ipm.png",
                  bev_image);
    }
    std::cout << "slot " << slot_index << ": render " << seconds << " s (4 cameras), valid "
              << valid << " px, marking pixels " << truth_pixels << ", IoU " << iou << "\n";
    EXPECT_GE(iou, 0.9) << "slot " << slot_index;
    worst = std::min(worst, iou);
  }
  std::cout << "worst marking-mask IoU " << worst << "\n";
}

TEST(SimSurround, PaintAndBoxesAppearWhereTheCameraModelProjectsThem) {
  const Scene scene(0);
  const SurroundRenderer& r = renderer(scene);
  const cv::Mat front = r.renderCamera(0, scene.T_w_b, 3);
  const perception::RigCamera& cam = r.rig().camera(0);
  const Eigen::Isometry3d T_c_w = (scene.T_w_b * cam.T_b_c).inverse();
  cv::Mat gray;
  cv::cvtColor(front, gray, cv::COLOR_BGR2GRAY);
  // Mid-points of fresh, wide strokes the front camera sees unoccluded: bright.
  int paint_checked = 0, paint_bright = 0;
  for (const PaintStroke& s : scene.world.paint) {
    if (s.brightness < 0.7 || (s.b - s.a).norm() < 0.2) continue;
    const Eigen::Vector2d m = 0.5 * (s.a + s.b);
    Eigen::Vector2d uv;
    const Eigen::Vector3d p_c = T_c_w * Eigen::Vector3d(m.x(), m.y(), 0.0);
    if (p_c.norm() > 8.0 || !cam.model->project(p_c, &uv) || !cam.model->isInImage(uv, 5.0))
      continue;
    if (r.groundPointOccluded(0, scene.T_w_b, m)) continue;
    ++paint_checked;
    paint_bright += gray.at<uint8_t>(cv::Point(std::lround(uv.x()), std::lround(uv.y()))) > 150;
  }
  EXPECT_GT(paint_checked, 5);
  EXPECT_GE(paint_bright, 0.9 * paint_checked) << paint_bright << " of " << paint_checked;
  // Ground points behind a box are reported occluded, and a box top in view is not floor.
  int occluded = 0;
  for (const WorldBox& box : scene.world.boxes) {
    if (box.kind != BoxKind::kCar && box.kind != BoxKind::kPillar) continue;
    const Eigen::Vector3d c_w = scene.T_w_b * cam.T_b_c.translation();
    const Eigen::Vector2d away = (box.center - c_w.head<2>()).normalized();
    const Eigen::Vector2d behind = box.center + (box.half_size.maxCoeff() + 0.3) * away;
    if ((box.center - c_w.head<2>()).norm() > 12.0) continue;
    occluded += r.groundPointOccluded(0, scene.T_w_b, behind);
  }
  EXPECT_GT(occluded, 0);
}

// Dataset::bev_image with bev.renderer = surround: the IPM of the ray-cast views, in the
// dataset's BEV geometry (body frame above the ground), with the ground-truth corners on paint.
TEST(SimSurround, DatasetBevImageFromTheSurroundViews) {
  SimConfig config;
  config.noise_free = true;
  config.bev.renderer = "surround";
  config.bev.surround_supersampling = 1;  // the quality is tested above; keep this one fast
  const Simulation sim = simulate("lot1", "left_90deg", 1, config);
  const Dataset& d = sim.dataset;
  ASSERT_EQ(d.calib.rig.size(), 4u);
  EXPECT_EQ(d.calib.rig.camera(0).name, "front");
  const perception::BevGeometry bev(d.calib.bev);
  int checked = 0, on_paint = 0;
  for (size_t frame = 0; frame < d.bev_frame_times.size(); frame += d.bev_frame_times.size() / 3) {
    const cv::Mat image = d.bev_image(frame);
    ASSERT_EQ(image.size(), cv::Size(bev.width(), bev.height()));
    ASSERT_EQ(image.type(), CV_8UC3);
    cv::Mat gray;
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    // The ego car is black.
    const Eigen::Vector2d car = bev.bodyToPixel(sim.footprint_b.center());
    EXPECT_EQ(gray.at<uint8_t>(cv::Point(std::lround(car.x()), std::lround(car.y()))), 0);
    for (const BevSlotObservation& s : d.bev_slots) {
      if (s.t != d.bev_frame_times[frame]) continue;
      for (int c = 0; c < 4; ++c) {
        if (!s.slot.corner_visible[c]) continue;
        const cv::Point p(std::lround(s.slot.corners_px[c].x()),
                          std::lround(s.slot.corners_px[c].y()));
        if (p.x < 1 || p.y < 1 || p.x >= gray.cols - 1 || p.y >= gray.rows - 1) continue;
        ++checked;
        on_paint += gray.at<uint8_t>(p) > 140;
      }
    }
  }
  std::cout << "surround BEV: " << on_paint << " of " << checked
            << " visible ground-truth corners on paint\n";
  EXPECT_GT(checked, 10);
  // The corners' visibility flags come from the direct renderer's camera sectors; the
  // stitcher picks cameras by incidence angle, so a few flagged corners are under a box.
  EXPECT_GE(on_paint, 0.85 * checked);
}

}  // namespace
}  // namespace vipsodom::datasets
