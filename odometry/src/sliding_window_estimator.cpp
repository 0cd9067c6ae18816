#include "vipsodom/odometry/sliding_window_estimator.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "vipsodom/factors/imu_wss_factor.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/factors/reprojection_factor.h"
#include "vipsodom/factors/slot_weighting.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/marginalizer.h"
#include "vipsodom/graph/values.h"
#include "vipsodom/perception/bev_corner_features.h"
#include "vipsodom/perception/slot_detector.h"
#include "vipsodom/perception/slot_tracker.h"

namespace vipsodom::odometry {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

Eigen::Isometry3d toIsometry(const Pose3& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = pose.R();
  T.translation() = pose.translation;
  return T;
}

Pose3 toPose3(const Eigen::Isometry3d& T) {
  return Pose3(Eigen::Quaterniond(T.linear()), T.translation());
}

double rotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.conjugate() * b).angle() * 180.0 / M_PI;
}

// Stage names of RunOutput::stage_names, in this order.
enum Stage {
  kPreintegration,
  kFrontend,
  kSlots,
  kLandmarks,
  kOptimization,
  kMarginalization,
  kNumStages
};
const std::vector<std::string>& stageNames() {
  static const std::vector<std::string> names = {
      "preintegration", "frontend", "slots", "landmarks", "optimization", "marginalization"};
  return names;
}

// Raw inertial and wheel samples of the run, sliced per preintegration interval.
class SensorBuffer {
 public:
  SensorBuffer(const datasets::Dataset& dataset, bool use_wss) : use_wss_(use_wss) {
    imu_.reserve(dataset.imu.size());
    for (const auto& sample : dataset.imu) imu_.push_back({sample.t, sample.gyro, sample.accel});
    wheel_.reserve(dataset.wheel.size());
    for (const auto& sample : dataset.wheel) wheel_.push_back({sample.t, sample.speed});
  }

  // True when samples cover [t_a, t_b] (one at or before t_a, one at or after t_b).
  bool covers(double t_a, double t_b) const {
    auto ok = [&](const auto& samples) {
      return !samples.empty() && samples.front().t <= t_a + 1e-9 && samples.back().t >= t_b - 1e-9;
    };
    return ok(imu_) && (!use_wss_ || ok(wheel_));
  }

  // `state_i`: pose and speed/bias at t_a, used to tell a standstill from a WSS dropout.
  factors::ImuWssPreintegration preintegrate(factors::ImuWssPreintegrationOptions options,
                                             double t_a, double t_b, const Pose3& pose_i,
                                             const SpeedBias& bias,
                                             const WheelDropoutConfig& dropout,
                                             const Eigen::Vector3d& gravity_w) const {
    const auto imu = slice(imu_, t_a, t_b);
    if (options.use_wss) {
      auto wheel = slice(wheel_, t_a, t_b);
      if (dropout.enabled)
        options.use_wss = wheelUsable(imu, wheel, pose_i, bias, dropout, gravity_w);
      if (options.use_wss)
        return factors::ImuWssPreintegration(options, t_a, t_b, imu, wheel, bias.accel_bias,
                                             bias.gyro_bias);
    }
    return factors::ImuWssPreintegration(options, t_a, t_b, imu, bias.accel_bias, bias.gyro_bias);
  }

 private:
  static bool wheelUsable(const std::vector<factors::ImuMeasurement>& imu,
                          const std::vector<factors::WheelSpeedMeasurement>& wheel,
                          const Pose3& pose_i, const SpeedBias& bias,
                          const WheelDropoutConfig& dropout, const Eigen::Vector3d& gravity_w) {
    int zeros = 0;
    for (const auto& sample : wheel) zeros += sample.speed == 0.0 ? 1 : 0;
    if (zeros == 0) return true;
    if (zeros != static_cast<int>(wheel.size())) return false;  // dropout edge
    // All zero: a standstill only if the IMU agrees.
    if (bias.velocity.norm() > dropout.standstill_max_speed) return false;
    const Eigen::Vector3d f_rest_b = pose_i.R().transpose() * (-gravity_w);
    for (const auto& sample : imu) {
      if ((sample.accel - bias.accel_bias - f_rest_b).norm() > dropout.standstill_max_accel)
        return false;
      if ((sample.gyro - bias.gyro_bias).norm() > dropout.standstill_max_gyro) return false;
    }
    return true;
  }

  template <class Sample>
  static std::vector<Sample> slice(const std::vector<Sample>& samples, double t_a, double t_b) {
    auto first = std::upper_bound(samples.begin(), samples.end(), t_a + 1e-9,
                                  [](double t, const Sample& s) { return t < s.t; });
    if (first != samples.begin()) --first;
    auto last = std::lower_bound(samples.begin(), samples.end(), t_b - 1e-9,
                                 [](const Sample& s, double t) { return s.t < t; });
    if (last != samples.end()) ++last;
    return std::vector<Sample>(first, last);
  }

  bool use_wss_;
  std::vector<factors::ImuMeasurement> imu_;
  std::vector<factors::WheelSpeedMeasurement> wheel_;
};

struct SlotObservation {
  int slot_id = -1;
  Eigen::Vector3d centre_b = Eigen::Vector3d::Zero();
  FactorHandle factor = 0;
  bool has_factor = false;
};

struct WindowFrame {
  std::uint64_t id = 0;  // X(id), V(id)
  double t = 0.0;
  bool keyframe = false;
  bool has_imu_factor = false;  // from the previous frame of the window
  FactorHandle imu_factor = 0;
  std::shared_ptr<factors::ImuWssFactor> imu;
  std::vector<SlotObservation> slots;
  int tracked_features = 0;
};

struct FeatureTrack {
  bool slot_corner = false;
  std::map<std::uint64_t, Eigen::Vector3d> observations;  // frame id → bearing (camera)
  std::optional<Key> landmark;
  std::uint64_t anchor_frame = 0;
  std::map<std::uint64_t, FactorHandle> factors;  // observing frame id → reprojection factor
};

// What the output needs of a frame when it was the newest.
struct OutputRecord {
  double t = 0.0;
  std::uint64_t frame_id = 0;
  std::optional<std::uint64_t> reference_frame;  // the keyframe before it, for batch mode
  Pose3 T_ref_frame;
};

class WindowRun {
 public:
  WindowRun(const SlidingWindowConfig& config, const datasets::Dataset& dataset)
      : config_(config),
        dataset_(dataset),
        sensors_(dataset, config.imu_wss.use_wss),
        bev_(dataset.calib.bev),
        backend_(config.backend.solver) {
    if (dataset.imu.empty())
      throw std::invalid_argument("dataset '" + dataset.name + "' has no IMU samples");
    if (config.imu_wss.use_wss && dataset.wheel.empty())
      throw std::invalid_argument("dataset '" + dataset.name +
                                  "' has no wheel-speed samples but the method uses WSS "
                                  "(factors.imu_wss.use_wss: true)");
    if (dataset.calib.rig.empty())
      throw std::invalid_argument("dataset '" + dataset.name + "' has no camera in calib.yaml");
    const auto& camera = dataset.calib.rig.camera(0);
    camera_ = camera.model.get();
    T_b_c_iso_ = camera.T_b_c;
    T_b_c_ = toPose3(camera.T_b_c);
    focal_px_ = camera_->intrinsics()[0];
    gravity_w_ = Eigen::Vector3d(0.0, 0.0, -dataset.calib.gravity);

    preintegration_options_ = config.imu_wss.preintegrationOptions(
        factors::WheelExtrinsics{dataset.calib.wheel.p_b_o, Eigen::Matrix3d::Identity()});
    if (config.imu_noise_from_dataset && dataset.calib.imu.gyro_noise_density > 0.0) {
      auto& noise = preintegration_options_.noise;
      noise.gyro_noise_density = dataset.calib.imu.gyro_noise_density;
      noise.accel_noise_density = dataset.calib.imu.accel_noise_density;
      noise.gyro_bias_random_walk = dataset.calib.imu.gyro_random_walk;
      noise.accel_bias_random_walk = dataset.calib.imu.accel_random_walk;
    }
    reprojection_noise_ = config.reprojection.noiseModel(focal_px_);
    slot_corner_noise_ =
        NoiseModel::isotropic(2, config.landmarks.slot_corner_pixel_sigma / focal_px_);
    tracker_ = frontend::makeFeatureTracker(config.frontend, *camera_);
    selector_ = std::make_unique<frontend::KeyframeSelector>(config.frontend, *camera_);
    if (config.useSlots()) {
      associator_ = perception::makeSlotAssociator(config.slots.tracking);
      if (config.slots.source == "detector")
        detector_ =
            perception::makeSlotDetector(YAML::Load(config.slots.detector_yaml), "slots.detector");
    }
    MarginalizerOptions marginalizer_options;
    marginalizer_options.eigenvalue_threshold = config.marginalization.eigenvalue_threshold;
    marginalizer_ = Marginalizer(marginalizer_options);
    if (config.backend.mode == "batch") batch_values_.emplace();
    output_.estimator = "sliding_window";
    output_.stage_names = stageNames();
  }

  RunOutput run() {
    const auto wall_start = Clock::now();
    const InitResult init = initializeFromDataset(dataset_, config_.init);
    if (!init.found) {
      output_.failed = true;
      output_.failure_reason = "initialization failed: " + init.message;
      event(0.0, "lost", output_.failure_reason);
      return std::move(output_);
    }
    event(init.t_end, "init", init.mode + ": " + init.message);
    init_ = init;
    groupFeatures();
    groupSlots();

    double t_previous = -1.0;
    for (std::size_t frame = 0; frame < dataset_.camera_frame_times.size(); ++frame) {
      const double t = dataset_.camera_frame_times[frame];
      if (init.mode == "moving" && t < init.t_end - 1e-9) continue;        // no state before init
      if (t_previous >= 0.0 && t <= t_previous) continue;                  // duplicate frame time
      if (!sensors_.covers(t_previous >= 0.0 ? t_previous : t, t)) break;  // inertial data ended
      processFrame(frame, t);
      t_previous = t;
      if (output_.failed) break;
    }
    if (config_.backend.mode == "batch" && !output_.failed) finishBatch();
    writeTrajectory();
    output_.stats["keyframes"] = static_cast<double>(keyframes_total_);
    output_.stats["landmarks"] = static_cast<double>(landmarks_total_);
    output_.stats["landmarks_rejected"] = static_cast<double>(landmarks_rejected_);
    output_.stats["slot_factors"] = static_cast<double>(slot_factors_total_);
    output_.stats["slots"] = static_cast<double>(slots_seen_.size());
    output_.stats["slot_corner_features"] = static_cast<double>(slot_corner_features_total_);
    output_.stats["solver_iterations_mean"] =
        solves_ > 0 ? static_cast<double>(iterations_total_) / solves_ : 0.0;
    output_.resets = resets_;
    const double frames = std::max<double>(1.0, static_cast<double>(output_.frame_timings.size()));
    output_.stats["features_per_frame"] = static_cast<double>(features_total_) / frames;
    output_.stats["parallax_px_mean"] = parallax_total_ / frames;
    output_.stats["frames"] = static_cast<double>(output_.frame_timings.size());
    output_.stats["resets"] = resets_;
    output_.stats["wall_time_s"] = secondsSince(wall_start);
    return std::move(output_);
  }

 private:
  // --- Inputs per frame ---------------------------------------------------------------------

  void groupFeatures() {
    // features are sorted by t; camera 0 (front) only.
    std::size_t index = 0;
    const auto& features = dataset_.features;
    frame_features_.resize(dataset_.camera_frame_times.size());
    for (std::size_t frame = 0; frame < dataset_.camera_frame_times.size(); ++frame) {
      const double t = dataset_.camera_frame_times[frame];
      while (index < features.size() && features[index].t < t - 1e-6) ++index;
      while (index < features.size() && features[index].t <= t + 1e-6) {
        if (features[index].camera == 0)
          frame_features_[frame].push_back(
              {static_cast<std::uint64_t>(features[index].feature_id), features[index].uv});
        ++index;
      }
    }
  }

  const std::vector<datasets::BevSlotObservation>& slotSource() const {
    if (config_.slots.source == "detections") return dataset_.bev_slot_detections;
    return dataset_.bev_slots;
  }

  void groupSlots() {
    if (!associator_) return;
    if (config_.slots.source == "detections" && dataset_.bev_slot_detections.empty() &&
        !dataset_.bev_slots.empty())
      throw std::invalid_argument(
          "dataset '" + dataset_.name +
          "' has no slot detections (slot_detections.csv) for slots.source: detections; use "
          "slots.source: slots (slots.csv) or detector");
    if (config_.slots.source == "detector" && !dataset_.bev_image)
      throw std::invalid_argument("dataset '" + dataset_.name +
                                  "' has no BEV images for slots.source: detector");
    bev_slots_.resize(dataset_.bev_frame_times.size());
    const auto& observations = slotSource();
    std::size_t index = 0;
    for (std::size_t frame = 0; frame < dataset_.bev_frame_times.size(); ++frame) {
      const double t = dataset_.bev_frame_times[frame];
      while (index < observations.size() && observations[index].t < t - 1e-6) ++index;
      while (index < observations.size() && observations[index].t <= t + 1e-6) {
        bev_slots_[frame].push_back(observations[index].slot);
        ++index;
      }
    }
  }

  std::vector<perception::SlotDetection> detectionsOfBevFrame(std::size_t bev_frame) {
    std::vector<perception::SlotDetection> detections;
    if (detector_) {
      const cv::Mat image = dataset_.bev_image(bev_frame);
      if (!image.empty()) detections = detector_->detect(image, bev_.metresPerPixel()).slots;
    } else {
      detections = bev_slots_[bev_frame];
    }
    detections.erase(std::remove_if(detections.begin(), detections.end(),
                                    [&](const perception::SlotDetection& d) {
                                      return d.confidence < config_.slots.min_confidence;
                                    }),
                     detections.end());
    return detections;
  }

  // --- Frame processing ---------------------------------------------------------------------

  factors::ImuWssPreintegration preintegrate(double t_a, double t_b, const Pose3& pose_a,
                                             const SpeedBias& speed_bias_a) const {
    return sensors_.preintegrate(preintegration_options_, t_a, t_b, pose_a, speed_bias_a,
                                 config_.wheel, gravity_w_);
  }

  void processFrame(std::size_t frame_index, double t) {
    std::array<double, kNumStages> stage_s{};
    auto stage_start = Clock::now();
    auto endStage = [&](Stage stage) {
      stage_s[stage] += secondsSince(stage_start);
      stage_start = Clock::now();
    };

    // 1. New frame and its predicted state.
    WindowFrame frame;
    frame.id = next_frame_id_++;
    frame.t = t;
    Pose3 predicted_pose;
    SpeedBias predicted_speed_bias;
    if (window_.empty()) {
      startWindow(frame);
      predicted_pose = values_.at<Pose3>(X(frame.id));
      predicted_speed_bias = values_.at<SpeedBias>(V(frame.id));
    } else {
      const WindowFrame& previous = window_.back();
      const Pose3 pose_i = values_.at<Pose3>(X(previous.id));
      const SpeedBias speed_bias_i = values_.at<SpeedBias>(V(previous.id));
      auto preintegration = preintegrate(previous.t, t, pose_i, speed_bias_i);
      factors::NavState state_i{pose_i.R(), pose_i.translation, speed_bias_i.velocity};
      const factors::NavState state_j = preintegration.predict(state_i, speed_bias_i.accel_bias,
                                                               speed_bias_i.gyro_bias, gravity_w_);
      predicted_pose = Pose3(Eigen::Quaterniond(state_j.R_w_b), state_j.p_w_b);
      predicted_speed_bias = speed_bias_i;
      predicted_speed_bias.velocity = state_j.v_w;
      values_.insert(X(frame.id), predicted_pose);
      values_.insert(V(frame.id), predicted_speed_bias);
      frame.imu = std::make_shared<factors::ImuWssFactor>(X(previous.id), V(previous.id),
                                                          X(frame.id), V(frame.id),
                                                          std::move(preintegration), gravity_w_);
      frame.imu_factor = addFactor(frame.imu);
      frame.has_imu_factor = true;
    }
    endStage(kPreintegration);

    // 2. Front end.
    static const cv::Mat kNoImage;
    frontend::FeatureFrame features = tracker_->track(t, kNoImage, frame_features_[frame_index]);
    endStage(kFrontend);

    // 3. Slots of a BEV frame paired with this camera frame.
    if (associator_) processSlots(frame, predicted_pose, t, features);
    endStage(kSlots);

    // 4. Keyframe decision (rotation-compensated parallax to the last keyframe).
    std::optional<Eigen::Matrix3d> R_ck_clast;
    for (auto it = window_.rbegin(); it != window_.rend(); ++it) {
      if (!it->keyframe) continue;
      const Eigen::Matrix3d R_w_clast = values_.at<Pose3>(X(it->id)).R() * T_b_c_.R();
      const Eigen::Matrix3d R_w_ck = predicted_pose.R() * T_b_c_.R();
      R_ck_clast = R_w_ck.transpose() * R_w_clast;
      break;
    }
    frame.keyframe = selector_->decide(features, R_ck_clast ? &*R_ck_clast : nullptr);
    frame.tracked_features = static_cast<int>(features.features.size());
    features_total_ += frame.tracked_features;
    parallax_total_ += features.parallax_px;
    window_.push_back(std::move(frame));
    WindowFrame& newest = window_.back();
    if (newest.keyframe) ++keyframes_total_;

    // 5. Landmarks.
    for (const auto& feature : features.features) observe(newest, feature);
    endStage(kLandmarks);

    // 6. Solve.
    const SolveSummary summary = backend_.solve(graph_, values_);
    ++solves_;
    iterations_total_ += summary.iterations;
    endStage(kOptimization);

    // 7. Bias re-propagation, outliers, failure checks.
    for (auto& f : window_) {
      if (!f.has_imu_factor) continue;
      f.imu->updateBiasEstimate(values_.at<SpeedBias>(f.imu->keys()[1]));
    }
    rejectOutlierLandmarks();
    const std::string failure = detectFailure(summary, predicted_pose, newest);
    if (!failure.empty()) {
      handleFailure(t, failure);
      endStage(kOptimization);
    } else {
      last_good_pose_ = values_.at<Pose3>(X(newest.id));
      last_good_speed_bias_ = values_.at<SpeedBias>(V(newest.id));
      recordOutput(newest);
      // 8. Window policy.
      applyWindowPolicy();
      endStage(kMarginalization);
    }

    FrameTiming timing;
    timing.t = t;
    timing.stage_s.assign(stage_s.begin(), stage_s.end());
    output_.frame_timings.push_back(std::move(timing));
  }

  void startWindow(WindowFrame& frame) {
    Pose3 pose;
    SpeedBias speed_bias;
    double position_sigma = 1e-3, rotation_sigma = 1e-3;
    double velocity_sigma = 0.05, accel_bias_sigma = 0.2, gyro_bias_sigma = 0.01;
    if (has_restart_state_) {
      pose = last_good_pose_;
      speed_bias = last_good_speed_bias_;
      // Continuity after a reset: the restart pose is the last good estimate; its
      // uncertainty relative to the past does not matter for the odometry.
      velocity_sigma = 0.3;
    } else {
      pose = Pose3(init_.q_w_b, Eigen::Vector3d::Zero());
      speed_bias.velocity = init_.v_w_b;
      speed_bias.accel_bias = init_.accel_bias;
      speed_bias.gyro_bias = init_.gyro_bias;
      // Roll and pitch come from gravity; the prior must not be tighter than that.
      rotation_sigma = std::max(1e-3, init_.tilt_sigma);
      velocity_sigma = std::max(0.01, init_.velocity_sigma);
      gyro_bias_sigma = std::max(1e-3, 3.0 * init_.gyro_bias_sigma);
    }
    values_.insert(X(frame.id), pose);
    values_.insert(V(frame.id), speed_bias);
    Eigen::VectorXd pose_sigmas(6);
    pose_sigmas << position_sigma, position_sigma, position_sigma, rotation_sigma, rotation_sigma,
        1e-3;
    auto pose_prior = std::make_shared<factors::Pose3PriorFactor>(
        X(frame.id), pose, NoiseModel::diagonal(pose_sigmas));
    Eigen::VectorXd speed_bias_value(9), speed_bias_sigmas(9);
    speed_bias_value << speed_bias.velocity, speed_bias.accel_bias, speed_bias.gyro_bias;
    speed_bias_sigmas << Eigen::Vector3d::Constant(velocity_sigma),
        Eigen::Vector3d::Constant(accel_bias_sigma), Eigen::Vector3d::Constant(gyro_bias_sigma);
    auto speed_bias_prior = std::make_shared<factors::EuclideanPriorFactor>(
        V(frame.id), "SpeedBias", speed_bias_value, NoiseModel::diagonal(speed_bias_sigmas));
    addFactor(pose_prior);
    addFactor(speed_bias_prior);
    frame.keyframe = true;
  }

  // --- Slots --------------------------------------------------------------------------------

  void processSlots(WindowFrame& frame, const Pose3& predicted_pose, double t,
                    frontend::FeatureFrame& features) {
    const Eigen::Isometry3d T_w_b = toIsometry(predicted_pose);
    while (next_bev_frame_ < dataset_.bev_frame_times.size() &&
           dataset_.bev_frame_times[next_bev_frame_] <= t + config_.slots.max_time_offset_s) {
      const std::size_t bev_frame = next_bev_frame_++;
      const double t_bev = dataset_.bev_frame_times[bev_frame];
      const bool paired = std::abs(t_bev - t) <= config_.slots.max_time_offset_s;
      const auto detections = detectionsOfBevFrame(bev_frame);
      std::vector<perception::MetricSlot> slots_w;
      slots_w.reserve(detections.size());
      for (const auto& detection : detections) {
        const auto slot_b = perception::slotToBody(
            detection, [&](const Eigen::Vector2d& uv) { return bev_.pixelToBody(uv); });
        slots_w.push_back(perception::transformSlot(T_w_b, slot_b, bev_.groundHeight()));
      }
      const std::vector<int> ids = associator_->associate(slots_w, t_bev);
      if (!paired) continue;  // tracks aged; no observation without a pose at that time

      std::vector<std::size_t> associated;
      std::vector<Eigen::Vector2d> centres_px;
      for (std::size_t i = 0; i < detections.size(); ++i) {
        if (ids[i] < 0) continue;
        associated.push_back(i);
        centres_px.push_back(detections[i].centerPx());
      }
      const double half_size_px = 0.5 * std::max(bev_.width(), bev_.height());
      const std::vector<double> alphas = factors::slotObservationWeights(
          centres_px, bev_.centerPixel(), half_size_px, config_.ps_registration.reweight);
      std::vector<perception::BevCornerFeature> corners;
      for (std::size_t a = 0; a < associated.size(); ++a) {
        const auto& detection = detections[associated[a]];
        const int slot_id = ids[associated[a]];
        slots_seen_.insert(slot_id);
        SlotObservation observation;
        observation.slot_id = slot_id;
        const Eigen::Vector2d centre_xy = bev_.pixelToBody(detection.centerPx());
        observation.centre_b = Eigen::Vector3d(centre_xy.x(), centre_xy.y(), bev_.groundHeight());
        if (config_.ps_registration.enabled) {
          const Key slot_key = S(static_cast<std::uint64_t>(slot_id));
          if (!values_.exists(slot_key))
            values_.insert(slot_key, Point3(T_w_b * observation.centre_b));
          auto factor = std::make_shared<factors::PsRegistrationFactor>(
              X(frame.id), slot_key, observation.centre_b,
              config_.ps_registration.centreNoise(alphas[a]), config_.ps_registration.loss);
          observation.factor = addFactor(factor);
          observation.has_factor = true;
          ++slot_factors_total_;
        }
        frame.slots.push_back(observation);
        if (config_.frontend.ps_features) {
          for (int c = 0; c < 4; ++c) {
            if (!detection.corner_visible[c]) continue;
            auto corner = perception::projectBevCornerToCamera(
                detection.corners_px[c], bev_, *camera_, T_b_c_iso_,
                static_cast<std::uint64_t>(slot_id), c);
            if (corner) corners.push_back(*corner);
          }
        }
      }
      if (!corners.empty())
        slot_corner_features_total_ +=
            frontend::injectSlotCorners(config_.frontend, corners, features);
    }
  }

  // --- Landmarks ----------------------------------------------------------------------------

  void observe(const WindowFrame& frame, const frontend::TrackedFeature& feature) {
    FeatureTrack& track = tracks_[feature.id];
    track.slot_corner = feature.slot_corner;
    track.observations[frame.id] = feature.bearing_c;
    if (track.landmark) {
      addReprojection(track, frame.id);
      return;
    }
    if (static_cast<int>(track.observations.size()) >= config_.landmarks.min_observations)
      triangulate(track);
  }

  Pose3 cameraPose(std::uint64_t frame_id) const { return values_.at<Pose3>(X(frame_id)) * T_b_c_; }

  void triangulate(FeatureTrack& track) {
    const std::uint64_t anchor = track.observations.begin()->first;
    const Eigen::Vector3d& f_anchor = track.observations.begin()->second;
    const Pose3 T_w_ca = cameraPose(anchor);
    const Eigen::Vector3d ray_a = T_w_ca.R() * f_anchor;
    // The other observation with the largest parallax.
    double best_angle = -1.0;
    std::uint64_t best = anchor;
    for (const auto& [frame_id, bearing] : track.observations) {
      if (frame_id == anchor) continue;
      const Eigen::Vector3d ray = cameraPose(frame_id).R() * bearing;
      const double angle = std::acos(std::clamp(ray.dot(ray_a), -1.0, 1.0));
      if (angle > best_angle) {
        best_angle = angle;
        best = frame_id;
      }
    }
    if (best_angle * 180.0 / M_PI < config_.landmarks.min_parallax_deg) return;
    // Midpoint of the two rays: minimize |c_a + d_a r_a − c_b − d_b r_b|².
    const Pose3 T_w_cb = cameraPose(best);
    const Eigen::Vector3d ray_b = T_w_cb.R() * track.observations.at(best);
    Eigen::Matrix2d A;
    A << ray_a.dot(ray_a), -ray_a.dot(ray_b), ray_a.dot(ray_b), -ray_b.dot(ray_b);
    const Eigen::Vector3d baseline = T_w_cb.translation - T_w_ca.translation;
    const Eigen::Vector2d rhs(baseline.dot(ray_a), baseline.dot(ray_b));
    if (std::abs(A.determinant()) < 1e-12) return;
    const Eigen::Vector2d depths = A.inverse() * rhs;
    if (depths.x() < config_.landmarks.min_depth_m || depths.x() > config_.landmarks.max_depth_m ||
        depths.y() < config_.landmarks.min_depth_m)
      return;
    // Every observation must agree with the triangulated point.
    const Eigen::Vector3d p_w = T_w_ca.translation + depths.x() * ray_a;
    for (const auto& [frame_id, bearing] : track.observations) {
      const Eigen::Vector3d p_c = cameraPose(frame_id).inverse() * p_w;
      const double angle = std::acos(std::clamp(p_c.normalized().dot(bearing), -1.0, 1.0));
      if (angle * focal_px_ > 2.0 * config_.landmarks.max_reprojection_px) return;
    }
    const Key key = L(next_landmark_id_++);
    values_.insert(key, InverseDepth{1.0 / depths.x()});
    track.landmark = key;
    track.anchor_frame = anchor;
    ++landmarks_total_;
    for (const auto& [frame_id, bearing] : track.observations)
      if (frame_id != anchor) addReprojection(track, frame_id);
  }

  void addReprojection(FeatureTrack& track, std::uint64_t frame_id) {
    if (frame_id == track.anchor_frame || track.factors.count(frame_id)) return;
    if (!config_.reprojection.enabled) return;
    auto factor = std::make_shared<factors::ReprojectionFactor>(
        X(track.anchor_frame), X(frame_id), *track.landmark,
        track.observations.at(track.anchor_frame), track.observations.at(frame_id), T_b_c_,
        track.slot_corner ? slot_corner_noise_ : reprojection_noise_, config_.reprojection.loss);
    track.factors[frame_id] = addFactor(factor);
  }

  void removeLandmark(FeatureTrack& track) {
    for (const auto& [frame_id, handle] : track.factors) removeFactor(handle);
    track.factors.clear();
    if (track.landmark && values_.exists(*track.landmark)) values_.erase(*track.landmark);
    track.landmark.reset();
    track.observations.clear();
  }

  void rejectOutlierLandmarks() {
    const double max_inverse_depth = 1.0 / config_.landmarks.min_depth_m;
    for (auto& [id, track] : tracks_) {
      if (!track.landmark) continue;
      const double inverse_depth = values_.at<InverseDepth>(*track.landmark).value;
      // Behind the camera or closer than the minimum depth after the solve: wrong landmark.
      bool bad = !(inverse_depth > 0.0) || inverse_depth > max_inverse_depth;
      if (!bad) {
        // Observations with a large error (pixel equivalents) are removed one by one; a
        // landmark left without any is removed.
        for (auto it = track.factors.begin(); it != track.factors.end();) {
          const Eigen::VectorXd r = graph_.at(it->second)->unwhitenedError(values_);
          if (r.norm() * focal_px_ > config_.landmarks.max_reprojection_px) {
            removeFactor(it->second);
            track.observations.erase(it->first);
            it = track.factors.erase(it);
          } else {
            ++it;
          }
        }
      }
      if (bad || track.factors.empty()) {
        removeLandmark(track);
        ++landmarks_rejected_;
      }
    }
  }

  // --- Failure detection --------------------------------------------------------------------

  std::string detectFailure(const SolveSummary& summary, const Pose3& predicted,
                            const WindowFrame& newest) {
    const auto& failure = config_.failure;
    if (!summary.usable) return "solver failed: " + summary.termination;
    const Pose3 pose = values_.at<Pose3>(X(newest.id));
    const SpeedBias speed_bias = values_.at<SpeedBias>(V(newest.id));
    if (!pose.translation.allFinite() || !speed_bias.velocity.allFinite())
      return "non-finite state";
    std::ostringstream why;
    if (speed_bias.accel_bias.norm() > failure.max_accel_bias)
      why << "accel bias " << speed_bias.accel_bias.norm() << " m/s² > " << failure.max_accel_bias;
    else if (speed_bias.gyro_bias.norm() > failure.max_gyro_bias)
      why << "gyro bias " << speed_bias.gyro_bias.norm() << " rad/s > " << failure.max_gyro_bias;
    else if (speed_bias.velocity.norm() > failure.max_speed)
      why << "speed " << speed_bias.velocity.norm() << " m/s > " << failure.max_speed;
    else if ((pose.translation - predicted.translation).norm() > failure.max_position_jump_m)
      why << "position jump " << (pose.translation - predicted.translation).norm() << " m";
    else if (rotationAngleDeg(pose.rotation, predicted.rotation) > failure.max_rotation_jump_deg)
      why << "rotation jump " << rotationAngleDeg(pose.rotation, predicted.rotation) << " deg";
    if (failure.min_tracked_features > 0) {
      // After a reset for lack of features the check re-arms only once features are back:
      // a long dark stretch is one failure, not one every min_tracked_frames.
      if (newest.tracked_features >= failure.min_tracked_features) feature_check_armed_ = true;
      few_features_frames_ =
          newest.tracked_features < failure.min_tracked_features ? few_features_frames_ + 1 : 0;
      if (why.str().empty() && feature_check_armed_ &&
          few_features_frames_ >= failure.min_tracked_frames)
        why << "fewer than " << failure.min_tracked_features << " features for "
            << few_features_frames_ << " frames";
    }
    return why.str();
  }

  void handleFailure(double t, const std::string& reason) {
    ++resets_;
    if (few_features_frames_ >= config_.failure.min_tracked_frames) feature_check_armed_ = false;
    few_features_frames_ = 0;
    event(t, "failure", reason);
    if (resets_ > config_.failure.max_resets) {
      output_.failed = true;
      output_.failure_reason =
          "lost track: " + std::to_string(resets_) + " resets (last: " + reason + ")";
      event(t, "lost", output_.failure_reason);
      return;
    }
    // Restart from the last good state, propagated to now by the IMU.
    if (has_output_) {
      const double t_last = last_output_t_;
      if (t > t_last && sensors_.covers(t_last, t)) {
        auto preintegration = preintegrate(t_last, t, last_good_pose_, last_good_speed_bias_);
        factors::NavState state{last_good_pose_.R(), last_good_pose_.translation,
                                last_good_speed_bias_.velocity};
        state = preintegration.predict(state, last_good_speed_bias_.accel_bias,
                                       last_good_speed_bias_.gyro_bias, gravity_w_);
        last_good_pose_ = Pose3(Eigen::Quaterniond(state.R_w_b), state.p_w_b);
        last_good_speed_bias_.velocity = state.v_w;
      }
    }
    // Before the first good frame the restart state is the initialization itself.
    has_restart_state_ = has_output_;
    clearWindow();
    event(t, "reset", "window cleared; restarting from the last good state");
    // A new window starts at this frame with the propagated state, so that the trajectory
    // stays continuous.
    WindowFrame frame;
    frame.id = next_frame_id_++;
    frame.t = t;
    startWindow(frame);
    window_.push_back(std::move(frame));
    recordOutput(window_.back());
  }

  void clearWindow() {
    graph_.clear();
    values_ = Values();
    backend_.reset();
    window_.clear();
    tracks_.clear();
    tracker_->reset();
    selector_->reset();
    batch_handles_.clear();
    if (config_.backend.mode == "batch") batch_broken_ = true;
  }

  // --- Window policy ------------------------------------------------------------------------

  void applyWindowPolicy() {
    // The previous frame stays only when it is a keyframe.
    if (window_.size() >= 3) {
      const WindowFrame& second_newest = window_[window_.size() - 2];
      if (!second_newest.keyframe) dropSecondNewest();
    }
    int keyframes = 0;
    for (std::size_t i = 0; i + 1 < window_.size(); ++i) keyframes += window_[i].keyframe ? 1 : 0;
    while (keyframes > config_.backend.window_size) {
      marginalizeOldest();
      --keyframes;
    }
  }

  void dropSecondNewest() {
    const std::size_t index = window_.size() - 2;
    WindowFrame& dropped = window_[index];
    WindowFrame& newest = window_.back();
    const WindowFrame& before = window_[index - 1];
    // Visual terms of the dropped frame.
    for (auto it = tracks_.begin(); it != tracks_.end();) {
      FeatureTrack& track = it->second;
      if (track.landmark && track.anchor_frame == dropped.id) {
        removeLandmark(track);
      } else if (track.factors.count(dropped.id)) {
        removeFactor(track.factors.at(dropped.id));
        track.factors.erase(dropped.id);
        if (track.factors.empty() && track.landmark) removeLandmark(track);
      }
      track.observations.erase(dropped.id);
      if (!track.landmark && track.observations.empty())
        it = tracks_.erase(it);
      else
        ++it;
    }
    for (const auto& observation : dropped.slots)
      if (observation.has_factor) removeFactor(observation.factor);
    // Merge the inertial intervals: before → newest.
    removeFactor(dropped.imu_factor);
    removeFactor(newest.imu_factor);
    // A marginalization prior never touches the newest frames (see marginalizeOldest), so
    // the dropped frame's variables have no factor left.
    values_.erase(X(dropped.id));
    values_.erase(V(dropped.id));
    const SpeedBias bias = values_.at<SpeedBias>(V(before.id));
    newest.imu = std::make_shared<factors::ImuWssFactor>(
        X(before.id), V(before.id), X(newest.id), V(newest.id),
        preintegrate(before.t, newest.t, values_.at<Pose3>(X(before.id)), bias), gravity_w_);
    newest.imu_factor = addFactor(newest.imu);
    removeOrphanSlots();
    window_.erase(window_.begin() + static_cast<std::ptrdiff_t>(index));
  }

  void removeOrphanSlots() {
    // Slot variables without any factor left (observed only by a dropped frame).
    std::vector<Key> orphans;
    for (const Key key : values_.keys())
      if (Symbol(key).chr() == 's' && graph_.factorsTouching(key).empty()) orphans.push_back(key);
    for (const Key key : orphans) values_.erase(key);
  }

  void marginalizeOldest() {
    const WindowFrame oldest = window_.front();
    const WindowFrame& newest = window_.back();
    std::set<Key> keys = {X(oldest.id), V(oldest.id)};
    // Landmarks anchored in the oldest frame go with it. Their observations in the newest
    // frame are dropped first, so that the prior never involves the newest frame (which may
    // still be dropped by the next window decision).
    for (auto it = tracks_.begin(); it != tracks_.end();) {
      FeatureTrack& track = it->second;
      const bool anchored_here = track.landmark && track.anchor_frame == oldest.id;
      if (anchored_here) {
        if (track.factors.count(newest.id)) {
          removeFactor(track.factors.at(newest.id));
          track.factors.erase(newest.id);
        }
        if (track.factors.empty()) {
          removeLandmark(track);
        } else {
          keys.insert(*track.landmark);
          if (batch_values_) saveBatchValue(*track.landmark);
          // Its information is now in the prior: later observations start a new landmark.
          track.landmark.reset();
          track.factors.clear();
          track.observations.clear();
        }
      } else {
        track.observations.erase(oldest.id);
      }
      if (!track.landmark && track.observations.empty())
        it = tracks_.erase(it);
      else
        ++it;
    }
    // Slots observed by no other frame of the window go as well; PS terms of the newest
    // frame on such slots are dropped like the visual ones.
    for (const auto& observation : oldest.slots) {
      const Key slot_key = S(static_cast<std::uint64_t>(observation.slot_id));
      if (!values_.exists(slot_key)) continue;
      bool seen_by_others = false;
      for (std::size_t i = 1; i + 1 < window_.size(); ++i)
        for (const auto& other : window_[i].slots)
          if (other.slot_id == observation.slot_id && other.has_factor) seen_by_others = true;
      if (!seen_by_others) {
        for (auto& other : window_.back().slots)
          if (other.slot_id == observation.slot_id && other.has_factor) {
            removeFactor(other.factor);
            other.has_factor = false;
          }
        keys.insert(slot_key);
        if (batch_values_) saveBatchValue(slot_key);
      }
    }
    if (batch_values_) {
      saveBatchValue(X(oldest.id));
      saveBatchValue(V(oldest.id));
    }
    if (config_.marginalization.enabled) {
      // marginalizeKeys replaces every factor touching the keys by the prior (in the window
      // graph only: the batch graph keeps them, and the prior is not a batch factor) and
      // erases the keys from values.
      const std::vector<FactorHandle> replaced = touching(keys);
      marginalizer_.marginalizeKeys(graph_, values_, keys);
      for (const auto handle : replaced) batch_handles_.erase(handle);
    } else {
      for (const auto handle : touching(keys)) {
        graph_.remove(handle);
        batch_handles_.erase(handle);  // stays in the batch graph
      }
      for (const Key key : keys)
        if (values_.exists(key)) values_.erase(key);
    }
    window_.pop_front();
    // The new oldest frame's IMU factor came from the marginalized frame: it is gone.
    window_.front().has_imu_factor = false;
    window_.front().imu.reset();
    removeOrphanSlots();
  }

  std::vector<FactorHandle> touching(const std::set<Key>& keys) const {
    std::set<FactorHandle> handles;
    for (const Key key : keys)
      for (const auto handle : graph_.factorsTouching(key)) handles.insert(handle);
    return {handles.begin(), handles.end()};
  }

  // --- Graph bookkeeping (window graph and the batch graph) ----------------------------------

  FactorHandle addFactor(std::shared_ptr<Factor> factor) {
    const FactorHandle handle = graph_.add(factor);
    if (config_.backend.mode == "batch") batch_handles_[handle] = batch_graph_.add(factor);
    return handle;
  }

  void removeFactor(FactorHandle handle) {
    graph_.remove(handle);
    auto it = batch_handles_.find(handle);
    if (it != batch_handles_.end()) {
      batch_graph_.remove(it->second);
      batch_handles_.erase(it);
    }
  }

  static void copyValue(const Values& from, Key key, Values& to) {
    if (to.exists(key))
      to.update(key, from.data(key));
    else
      to.insert(key, from.type(key).name, from.data(key));
  }

  void saveBatchValue(Key key) {
    if (values_.exists(key)) copyValue(values_, key, *batch_values_);
  }

  // --- Output -------------------------------------------------------------------------------

  void recordOutput(const WindowFrame& newest) {
    OutputRecord record;
    record.t = newest.t;
    record.frame_id = newest.id;
    const Pose3 pose = values_.at<Pose3>(X(newest.id));
    for (std::size_t i = window_.size() - 1; i-- > 0;) {
      if (!window_[i].keyframe) continue;  // a non-keyframe is dropped: not a reference
      record.reference_frame = window_[i].id;
      record.T_ref_frame = values_.at<Pose3>(X(window_[i].id)).inverse() * pose;
      break;
    }
    records_.push_back(record);
    output_poses_.push_back({newest.t, pose});
    has_output_ = true;
    last_output_t_ = newest.t;
  }

  void finishBatch() {
    if (batch_broken_) {
      event(last_output_t_, "warning",
            "batch mode after a reset: the batch graph is split; keeping the online estimate");
      return;
    }
    // Current window values join the saved ones.
    for (const Key key : values_.keys()) copyValue(values_, key, *batch_values_);
    // Drop values no batch factor uses (e.g. slots only in dropped frames).
    const std::set<Key> used = batch_graph_.keys();
    for (const Key key : batch_values_->keys())
      if (!used.count(key)) batch_values_->erase(key);
    CeresBackend batch_backend(config_.backend.batch_solver);
    const auto start = Clock::now();
    const SolveSummary summary = batch_backend.solve(batch_graph_, *batch_values_);
    output_.stats["batch_solve_s"] = secondsSince(start);
    output_.stats["batch_iterations"] = summary.iterations;
    output_.stats["batch_factors"] = static_cast<double>(batch_graph_.size());
    if (!summary.usable) {
      event(last_output_t_, "warning", "batch solve failed: " + summary.termination);
      return;
    }
    for (std::size_t i = 0; i < records_.size(); ++i) {
      const OutputRecord& record = records_[i];
      if (batch_values_->exists(X(record.frame_id))) {
        output_poses_[i].second = batch_values_->at<Pose3>(X(record.frame_id));
      } else if (record.reference_frame && batch_values_->exists(X(*record.reference_frame))) {
        output_poses_[i].second =
            batch_values_->at<Pose3>(X(*record.reference_frame)) * record.T_ref_frame;
      }
    }
  }

  void writeTrajectory() {
    output_.trajectory.reserve(output_poses_.size());
    for (const auto& [t, pose] : output_poses_) {
      datasets::StampedPose stamped;
      stamped.t = t;
      stamped.p = pose.translation;
      stamped.q = pose.rotation;
      output_.trajectory.push_back(stamped);
    }
  }

  void event(double t, const std::string& kind, const std::string& message) {
    output_.events.push_back({t, kind, message});
  }

  const SlidingWindowConfig& config_;
  const datasets::Dataset& dataset_;
  SensorBuffer sensors_;
  perception::BevGeometry bev_;
  CeresBackend backend_;
  Marginalizer marginalizer_;
  const perception::CameraModel* camera_ = nullptr;
  Eigen::Isometry3d T_b_c_iso_ = Eigen::Isometry3d::Identity();
  Pose3 T_b_c_;
  double focal_px_ = 1.0;
  Eigen::Vector3d gravity_w_;
  factors::ImuWssPreintegrationOptions preintegration_options_;
  NoiseModel reprojection_noise_ = NoiseModel::unit(2);
  NoiseModel slot_corner_noise_ = NoiseModel::unit(2);
  std::unique_ptr<frontend::FeatureTracker> tracker_;
  std::unique_ptr<frontend::KeyframeSelector> selector_;
  std::unique_ptr<perception::SlotAssociator> associator_;
  std::unique_ptr<perception::SlotDetector> detector_;
  InitResult init_;

  std::vector<std::vector<frontend::FeatureMeasurement>> frame_features_;
  std::vector<std::vector<perception::SlotDetection>> bev_slots_;
  std::size_t next_bev_frame_ = 0;

  FactorGraph graph_;
  Values values_;
  std::deque<WindowFrame> window_;
  std::map<std::uint64_t, FeatureTrack> tracks_;
  std::uint64_t next_frame_id_ = 0;
  std::uint64_t next_landmark_id_ = 0;

  // Batch mode: every factor of kept frames, and the values of marginalized variables.
  FactorGraph batch_graph_;
  std::map<FactorHandle, FactorHandle> batch_handles_;  // window handle → batch handle
  std::optional<Values> batch_values_;
  bool batch_broken_ = false;

  Pose3 last_good_pose_;
  SpeedBias last_good_speed_bias_;
  bool has_restart_state_ = false;
  bool has_output_ = false;
  double last_output_t_ = 0.0;
  int few_features_frames_ = 0;
  bool feature_check_armed_ = true;
  int resets_ = 0;

  std::vector<OutputRecord> records_;
  std::vector<std::pair<double, Pose3>> output_poses_;
  RunOutput output_;
  long keyframes_total_ = 0, landmarks_total_ = 0, landmarks_rejected_ = 0;
  long slot_factors_total_ = 0, slot_corner_features_total_ = 0;
  long solves_ = 0, iterations_total_ = 0;
  long features_total_ = 0;
  double parallax_total_ = 0.0;
  std::set<int> slots_seen_;
};

}  // namespace

SlidingWindowEstimator::SlidingWindowEstimator(SlidingWindowConfig config)
    : config_(std::move(config)) {}

SlidingWindowEstimator::~SlidingWindowEstimator() = default;

RunOutput SlidingWindowEstimator::run(const datasets::Dataset& dataset) {
  WindowRun run(config_, dataset);
  return run.run();
}

std::unique_ptr<Estimator> makeSlidingWindowEstimator(const YAML::Node& method_config,
                                                      const std::string& context) {
  return std::make_unique<SlidingWindowEstimator>(
      SlidingWindowConfig::fromYaml(method_config, context));
}

}  // namespace vipsodom::odometry
