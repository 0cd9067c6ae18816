// Keyframe selection (parallax with and without rotation compensation, too few tracks) and the
// injection of slot corners.
#include <gtest/gtest.h>

#include <map>

#include "frontend_test_scenes.h"
#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {
namespace {

constexpr double kFocal = 400.0;

// Points in the camera's x–z plane (y = 0): a rotation about the y axis turns every bearing
// by exactly the rotation angle.
std::vector<Eigen::Vector3d> pointsInHorizontalPlane(int count) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    const double angle = -0.6 + 1.2 * i / (count - 1);
    const double depth = 5.0 + (i % 7);
    points.emplace_back(depth * std::sin(angle), 0.0, depth * std::cos(angle));
  }
  return points;
}

// Features of points[first, last) (all when last = 0), feature id = point index.
FeatureFrame observe(const std::vector<Eigen::Vector3d>& points, const Eigen::Isometry3d& T_c_w,
                     double t, std::size_t first = 0, std::size_t last = 0) {
  FeatureFrame frame;
  frame.t = t;
  for (std::size_t i = first; i < (last ? last : points.size()); ++i) {
    TrackedFeature f;
    f.id = i;
    f.bearing_c = (T_c_w * points[i]).normalized();
    f.uv = kFocal * f.bearing_c.head<2>() / f.bearing_c.z() + Eigen::Vector2d(319.5, 239.5);
    frame.features.push_back(f);
  }
  return frame;
}

Eigen::Isometry3d rotationAboutY(double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return T;
}

TEST(KeyframeSelector, FirstFrameIsAKeyframe) {
  const auto camera = scenes::pinhole(640, 480, kFocal);
  KeyframeSelector selector(FrontendConfig(), camera);
  FeatureFrame f = observe(pointsInHorizontalPlane(50), Eigen::Isometry3d::Identity(), 0.0);
  EXPECT_TRUE(selector.decide(f));
  EXPECT_TRUE(f.keyframe);
  EXPECT_DOUBLE_EQ(f.parallax_px, 0.0);
  // The same view again: no parallax, enough tracks.
  FeatureFrame g = observe(pointsInHorizontalPlane(50), Eigen::Isometry3d::Identity(), 0.1);
  EXPECT_FALSE(selector.decide(g));
  EXPECT_NEAR(g.parallax_px, 0.0, 1e-9);
  selector.reset();
  EXPECT_TRUE(selector.decide(g));
}

TEST(KeyframeSelector, PureRotationIsParallaxOnlyWithoutCompensation) {
  const auto camera = scenes::pinhole(640, 480, kFocal);
  const auto points = pointsInHorizontalPlane(60);
  const double angle = 3.0 * M_PI / 180.0;  // 20.9 px at f = 400
  const Eigen::Isometry3d T_c1_c0 = rotationAboutY(angle);
  const Eigen::Matrix3d R_c1_c0 = T_c1_c0.linear();

  KeyframeSelector plain(FrontendConfig(), camera);
  FeatureFrame k0 = observe(points, Eigen::Isometry3d::Identity(), 0.0);
  plain.decide(k0);
  FeatureFrame f1 = observe(points, T_c1_c0, 0.1);
  EXPECT_TRUE(plain.decide(f1));
  EXPECT_NEAR(f1.parallax_px, angle * kFocal, 1e-9);

  KeyframeSelector compensated(FrontendConfig(), camera);
  FeatureFrame c0 = observe(points, Eigen::Isometry3d::Identity(), 0.0);
  compensated.decide(c0);
  FeatureFrame c1 = observe(points, T_c1_c0, 0.1);
  EXPECT_FALSE(compensated.decide(c1, &R_c1_c0));
  EXPECT_NEAR(c1.parallax_px, 0.0, 1e-9);
  // A wrong rotation (the opposite turn) doubles the parallax instead.
  const Eigen::Matrix3d R_wrong = R_c1_c0.transpose();
  FeatureFrame c2 = observe(points, T_c1_c0, 0.2);
  EXPECT_TRUE(compensated.decide(c2, &R_wrong));
  EXPECT_NEAR(c2.parallax_px, 2.0 * angle * kFocal, 1e-9);
}

TEST(KeyframeSelector, TranslationParallaxAgainstTheThresholdAndNewReference) {
  const auto camera = scenes::pinhole(640, 480, kFocal);
  // All points 10 m ahead near the axis: a sideways step of d gives ≈ d / 10 rad.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) points.emplace_back(-0.5 + 0.025 * i, -0.3 + 0.015 * i, 10.0);
  auto step = [](double x) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(-x, 0.0, 0.0);  // camera moved by +x
    return T;
  };
  FrontendConfig config;
  config.keyframe_parallax_px = 10.0;
  KeyframeSelector selector(config, camera);
  FeatureFrame f0 = observe(points, step(0.0), 0.0);
  selector.decide(f0);
  FeatureFrame f1 = observe(points, step(0.2), 0.1);  // ≈ 8 px
  EXPECT_FALSE(selector.decide(f1));
  EXPECT_GT(f1.parallax_px, 7.5);
  EXPECT_LT(f1.parallax_px, 8.1);
  FeatureFrame f2 = observe(points, step(0.27), 0.2);  // ≈ 10.8 px
  EXPECT_TRUE(selector.decide(f2));
  EXPECT_GT(f2.parallax_px, 10.0);
  // f2 is the new reference: a small further step is measured from it.
  FeatureFrame f3 = observe(points, step(0.32), 0.3);  // ≈ 2 px
  EXPECT_FALSE(selector.decide(f3));
  EXPECT_GT(f3.parallax_px, 1.8);
  EXPECT_LT(f3.parallax_px, 2.1);
}

TEST(KeyframeSelector, TooFewSharedFeaturesMakeAKeyframe) {
  const auto camera = scenes::pinhole(640, 480, kFocal);
  FrontendConfig config;
  config.keyframe_min_tracked = 20;
  KeyframeSelector selector(config, camera);
  const auto points = pointsInHorizontalPlane(150);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  FeatureFrame f0 = observe(points, I, 0.0, 0, 60);
  selector.decide(f0);
  // Same view (no parallax), but only ids 41..59 are shared (19 < 20): the rest re-detected.
  FeatureFrame f1 = observe(points, I, 0.1, 41, 101);
  EXPECT_TRUE(selector.decide(f1));
  EXPECT_NEAR(f1.parallax_px, 0.0, 1e-9);
  // f1 (ids 41..100) is the reference now: ids 81..100 shared, exactly 20.
  FeatureFrame f2 = observe(points, I, 0.2, 81, 141);
  EXPECT_FALSE(selector.decide(f2));
  // 82..100: 19 shared.
  FeatureFrame f3 = observe(points, I, 0.3, 82, 142);
  EXPECT_TRUE(selector.decide(f3));
}

TrackedFeature ordinary(std::uint64_t id, double u, double v) {
  TrackedFeature f;
  f.id = id;
  f.uv = Eigen::Vector2d(u, v);
  f.bearing_c = Eigen::Vector3d((u - 319.5) / kFocal, (v - 239.5) / kFocal, 1.0).normalized();
  f.track_length = 5;
  return f;
}

perception::BevCornerFeature corner(std::uint64_t slot, int index, double u, double v) {
  perception::BevCornerFeature c;
  c.feature_id = perception::slotCornerFeatureId(slot, index);
  c.uv = Eigen::Vector2d(u, v);
  c.bearing_c = 2.0 * Eigen::Vector3d((u - 319.5) / kFocal, (v - 239.5) / kFocal, 1.0);
  return c;
}

TEST(SlotCornerInjection, CornerReplacesNearbyFeaturesAndKeepsItsId) {
  FrontendConfig config;
  config.ps_min_distance_px = 10.0;
  FeatureFrame frame;
  frame.features = {ordinary(1, 100, 100), ordinary(2, 200, 200), ordinary(3, 108, 104),
                    ordinary(4, 300, 300)};
  const std::vector<perception::BevCornerFeature> corners = {
      corner(7, 0, 104, 100),  // 4 px from feature 1, 5.7 px from feature 3
      corner(7, 1, 400, 400),  // free space
      corner(8, 2, 403, 400),  // another slot's corner 3 px away: corners never replace corners
      corner(7, 0, 104, 100),  // the same corner again
      corner(9, 3, 309, 300),  // 9 px from feature 4 (< 10): replaces it
  };
  EXPECT_EQ(injectSlotCorners(config, corners, frame), 4);
  std::map<std::uint64_t, TrackedFeature> by_id;
  for (const TrackedFeature& f : frame.features) by_id[f.id] = f;
  EXPECT_EQ(by_id.size(), frame.features.size());  // no duplicate ids
  EXPECT_FALSE(by_id.count(1));
  EXPECT_FALSE(by_id.count(3));
  EXPECT_FALSE(by_id.count(4));
  EXPECT_TRUE(by_id.count(2));
  const TrackedFeature& c = by_id.at(perception::slotCornerFeatureId(7, 0));
  EXPECT_TRUE(c.slot_corner);
  EXPECT_EQ(c.uv, Eigen::Vector2d(104, 100));
  EXPECT_NEAR(c.bearing_c.norm(), 1.0, 1e-12);  // normalized
  EXPECT_TRUE(by_id.count(perception::slotCornerFeatureId(8, 2)));
  EXPECT_TRUE(by_id.count(perception::slotCornerFeatureId(9, 3)));
  EXPECT_EQ(frame.features.size(), 5u);
}

TEST(SlotCornerInjection, SwitchedOffOrZeroDistance) {
  FrontendConfig config;
  config.ps_features = false;
  FeatureFrame frame;
  frame.features = {ordinary(1, 100, 100)};
  EXPECT_EQ(injectSlotCorners(config, {corner(1, 0, 100, 100)}, frame), 0);
  ASSERT_EQ(frame.features.size(), 1u);
  EXPECT_EQ(frame.features[0].id, 1u);

  config.ps_features = true;
  config.ps_min_distance_px = 0.0;  // merge without replacing anything
  EXPECT_EQ(injectSlotCorners(config, {corner(1, 0, 100, 100)}, frame), 1);
  EXPECT_EQ(frame.features.size(), 2u);

  perception::BevCornerFeature bad = corner(1, 1, 50, 50);
  bad.feature_id = 12;  // an ordinary id
  EXPECT_THROW(injectSlotCorners(config, {bad}, frame), std::invalid_argument);
}

TEST(SlotCornerInjection, TrackerStateIsUnaffected) {
  // The tracker keeps tracking a feature hidden by a corner; it reappears once the corner is
  // gone (a gap in its observations, not a new track).
  FrontendConfig config;
  config.ransac = false;
  const auto camera = scenes::pinhole(640, 480, kFocal);
  auto tracker = makeFeatureTracker(config, camera);
  FeatureFrame f0 = tracker->track(0.0, cv::Mat(), {{1, {100, 100}}, {2, {300, 300}}});
  EXPECT_EQ(injectSlotCorners(config, {corner(5, 0, 103, 100)}, f0), 1);
  EXPECT_EQ(f0.features.size(), 2u);
  FeatureFrame f1 = tracker->track(0.1, cv::Mat(), {{1, {101, 100}}, {2, {301, 300}}});
  ASSERT_EQ(f1.features.size(), 2u);
  for (const TrackedFeature& f : f1.features) EXPECT_EQ(f.track_length, 2);
}

}  // namespace
}  // namespace vipsodom::frontend
