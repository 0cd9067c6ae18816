#include "vipsodom/perception/marking_points.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "paint_sampling.h"
#include "slot_detector_yaml_util.h"

namespace vipsodom::perception {

MarkingPointOptions MarkingPointOptions::fromYaml(const YAML::Node& node,
                                                  const std::string& context) {
  MarkingPointOptions o;
  detail::readNumericOptions(node, context,
                             {{"min_junction_angle_deg", &o.min_junction_angle_deg},
                              {"end_tolerance_m", &o.end_tolerance_m},
                              {"max_gap_m", &o.max_gap_m},
                              {"max_bridged_gap_m", &o.max_bridged_gap_m},
                              {"min_bridge_ridge_fraction", &o.min_bridge_ridge_fraction},
                              {"full_long_branch_m", &o.full_long_branch_m},
                              {"full_short_branch_m", &o.full_short_branch_m},
                              {"full_contrast", &o.full_contrast},
                              {"full_ridge_fraction", &o.full_ridge_fraction},
                              {"min_stub_partner_length_m", &o.min_stub_partner_length_m},
                              {"compact_min_branch_m", &o.compact_min_branch_m},
                              {"compact_max_gap_m", &o.compact_max_gap_m},
                              {"nms_radius_m", &o.nms_radius_m},
                              {"border_margin_m", &o.border_margin_m},
                              {"refine_window_m", &o.refine_window_m}});
  return o;
}

namespace {

double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

struct Line {
  Eigen::Vector2d point, dir;
};

std::optional<Eigen::Vector2d> intersect(const Line& a, const Line& b) {
  const double det = a.dir.x() * (-b.dir.y()) - a.dir.y() * (-b.dir.x());
  if (std::abs(det) < 1e-9) return std::nullopt;
  const Eigen::Vector2d rhs = b.point - a.point;
  const double t = (rhs.x() * (-b.dir.y()) - rhs.y() * (-b.dir.x())) / det;
  return a.point + t * a.dir;
}

// Weighted principal line of the paint pixels near `line` within `window` of `centre`,
// leaving out the pixels of the crossing line so that the junction does not pull it.
std::optional<Line> refitLocally(const MarkingImages& images, const Line& line, double half_width,
                                 const Line& other, double other_half_width,
                                 const Eigen::Vector2d& centre, double window) {
  const Eigen::Vector2d n(-line.dir.y(), line.dir.x());
  const Eigen::Vector2d n_other(-other.dir.y(), other.dir.x());
  const int x0 = std::max(0, static_cast<int>(centre.x() - window));
  const int x1 = std::min(images.mask.cols - 1, static_cast<int>(centre.x() + window));
  const int y0 = std::max(0, static_cast<int>(centre.y() - window));
  const int y1 = std::min(images.mask.rows - 1, static_cast<int>(centre.y() + window));
  double sw = 0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  std::vector<std::pair<Eigen::Vector2d, double>> samples;
  for (int y = y0; y <= y1; ++y) {
    const uchar* m = images.mask.ptr<uchar>(y);
    const float* r = images.relative.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      if (!m[x]) continue;
      const Eigen::Vector2d p(x, y);
      if (std::abs(n.dot(p - line.point)) > half_width) continue;
      if (std::abs(n_other.dot(p - other.point)) < other_half_width) continue;
      if (std::abs(line.dir.dot(p - centre)) > window) continue;
      samples.emplace_back(p, std::max(1e-3, static_cast<double>(r[x])));
    }
  }
  if (samples.size() < 6) return std::nullopt;
  for (const auto& [p, w] : samples) {
    mean += w * p;
    sw += w;
  }
  mean /= sw;
  for (const auto& [p, w] : samples) scatter += w * (p - mean) * (p - mean).transpose();
  // Principal axis of the 2x2 scatter in closed form.
  const double sxx = scatter(0, 0), syy = scatter(1, 1), sxy = scatter(0, 1);
  const double half_trace = 0.5 * (sxx + syy);
  const double root = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  const double major = half_trace + root, minor = half_trace - root;
  // A stub that is too short gives a poorly defined direction; keep the global one then.
  if (major < 4.0 * std::max(minor, 1e-9)) return std::nullopt;
  const double angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
  if (dir.dot(line.dir) < 0) dir = -dir;
  if (dir.dot(line.dir) < std::cos(10.0 * M_PI / 180.0)) return std::nullopt;
  return Line{mean, dir};
}

struct Side {
  bool ok = false;
  std::vector<std::pair<Eigen::Vector2d, double>> branches;  // direction, length
};

// Where the junction at parameter t lies on a segment of length len: the branches it has.
Side branchesAt(double t, double len, const Eigen::Vector2d& dir, double end_tol, double gap) {
  Side side;
  if (t < -gap || t > len + gap) return side;
  side.ok = true;
  const bool near_start = t<end_tol, near_end = t> len - end_tol;
  if (near_start && (!near_end || t < len - t)) {
    side.branches.push_back({dir, len - t});
  } else if (near_end) {
    side.branches.push_back({-dir, t});
  } else {
    side.branches.push_back({dir, len - t});
    side.branches.push_back({-dir, t});
  }
  return side;
}

// Whether the stretch from `start` along `dir` (length `length`) is faint paint: paint
// that fades near a corner (worn, or next to a bright area that raises the local ground
// level) drops out of the mask, but is still a ridge, brighter than the ground on both
// flanks at `flank` from the centre (at least `min_fraction` of the 1 px steps).
bool faintPaint(const cv::Mat& gray, const cv::Mat& valid, const Eigen::Vector2d& start,
                const Eigen::Vector2d& dir, double length, double flank, double min_fraction) {
  return length <= 0.0 ||
         detail::ridgeFraction(gray, valid, start, dir, length, flank) >= min_fraction;
}

}  // namespace

std::vector<MarkingPoint> findMarkingPoints(const std::vector<MarkingLineSegment>& segments,
                                            const MarkingImages& images, double metres_per_pixel,
                                            const MarkingPointOptions& options) {
  const double px = 1.0 / metres_per_pixel;
  const double min_sin = std::sin(options.min_junction_angle_deg * M_PI / 180.0);
  std::vector<MarkingPoint> candidates;
  for (size_t i = 0; i < segments.size(); ++i) {
    for (size_t j = i + 1; j < segments.size(); ++j) {
      const MarkingLineSegment& a = segments[i];
      const MarkingLineSegment& b = segments[j];
      // A stub makes a junction only with a long line (texture gives many short pieces),
      // or as a branch of a compact T mark (checked below, on the paint).
      bool needs_compact_t = false;
      if (a.is_stub || b.is_stub) {
        const MarkingLineSegment& partner = a.is_stub ? b : a;
        needs_compact_t =
            partner.is_stub || partner.length() < options.min_stub_partner_length_m * px;
      }
      const Line la{a.p0, a.direction()}, lb{b.p0, b.direction()};
      const double sin_angle = std::abs(la.dir.x() * lb.dir.y() - la.dir.y() * lb.dir.x());
      if (sin_angle < min_sin) continue;
      const auto p = intersect(la, lb);
      if (!p) continue;
      // Gaps up to max_gap_m are accepted as they are; longer ones, up to
      // max_bridged_gap_m, only when the gap is faint paint (see faintPaint).
      const double gap_limit = std::max(options.max_gap_m, options.max_bridged_gap_m) * px;
      const double ta = la.dir.dot(*p - a.p0), tb = lb.dir.dot(*p - b.p0);
      const Side sa = branchesAt(ta, a.length(), la.dir, options.end_tolerance_m * px, gap_limit);
      const Side sb = branchesAt(tb, b.length(), lb.dir, options.end_tolerance_m * px, gap_limit);
      if (!sa.ok || !sb.ok) continue;
      const int xi = static_cast<int>(std::lround(p->x())),
                yi = static_cast<int>(std::lround(p->y()));
      if (xi < 0 || yi < 0 || xi >= images.valid.cols || yi >= images.valid.rows ||
          !images.valid.at<uchar>(yi, xi))
        continue;
      // Next to the image border a branch towards it is cut: the T or L shape cannot be
      // verified, and car bodies and kerbs leaving the image make false junctions there.
      const double margin = options.border_margin_m * px;
      if (p->x() < margin || p->y() < margin || p->x() > images.valid.cols - 1 - margin ||
          p->y() > images.valid.rows - 1 - margin)
        continue;
      auto gapBridged = [&](const MarkingLineSegment& s, const Line& l, double t,
                            const MarkingLineSegment& other) {
        const double beyond = std::max(-t, t - s.length());
        if (beyond <= options.max_gap_m * px) return true;
        const Eigen::Vector2d end = t < 0 ? s.p0 : s.p1;
        const Eigen::Vector2d dir = t < 0 ? Eigen::Vector2d(-l.dir) : l.dir;
        return faintPaint(images.gray, images.valid, end, dir, beyond - 0.5 * other.width_px,
                          0.5 * s.width_px + 2.0, options.min_bridge_ridge_fraction);
      };
      if (!gapBridged(a, la, ta, b) || !gapBridged(b, lb, tb, a)) continue;

      // Sub-pixel refinement on the paint around the junction.
      Eigen::Vector2d position = *p;
      const double window = options.refine_window_m * px;
      const auto ra = refitLocally(images, la, 0.5 * a.width_px + 2.0, lb, 0.5 * b.width_px + 1.0,
                                   position, window);
      const auto rb = refitLocally(images, lb, 0.5 * b.width_px + 2.0, la, 0.5 * a.width_px + 1.0,
                                   position, window);
      const auto refined = intersect(ra ? *ra : la, rb ? *rb : lb);
      if (refined && (*refined - position).norm() < 0.5 * std::max(a.width_px, b.width_px) + 2.0)
        position = *refined;

      MarkingPoint mp;
      mp.position_px = position;
      double longest = 0, shortest = 1e18;
      for (const Side* s : {&sa, &sb}) {
        for (const auto& [dir, len] : s->branches) {
          mp.branch_directions.push_back(dir);
          mp.branch_lengths_px.push_back(len);
          longest = std::max(longest, len);
          shortest = std::min(shortest, len);
        }
      }
      const size_t n = mp.branch_directions.size();
      mp.shape = n == 2   ? MarkingPointShape::kL
                 : n == 3 ? MarkingPointShape::kT
                          : MarkingPointShape::kCross;
      // Compact T marks (a short bar and stem painted instead of full lines) have no long
      // branch. They count when all three branches are solid paint for at least
      // compact_min_branch_m, measured on the mask from the junction: texture junctions
      // rarely have three such branches.
      double c_compact = 0.0;
      if (n == 3 && options.compact_min_branch_m > 0.0) {
        double shortest_run = 1e18;
        for (const Eigen::Vector2d& dir : mp.branch_directions)
          shortest_run = std::min(shortest_run, detail::paintRun(images.mask, position, dir,
                                                                 options.compact_max_gap_m * px,
                                                                 options.full_short_branch_m * px));
        if (shortest_run >= options.compact_min_branch_m * px)
          c_compact = clamp01(shortest_run / (options.full_short_branch_m * px));
      }
      if (needs_compact_t && c_compact <= 0.0) continue;
      const double c_len = std::max(clamp01(longest / (options.full_long_branch_m * px)) *
                                        clamp01(shortest / (options.full_short_branch_m * px)),
                                    c_compact);
      const double c_contrast =
          clamp01(std::min(a.relative_contrast, b.relative_contrast) / options.full_contrast);
      const double c_angle = clamp01((sin_angle - min_sin) / (std::sin(M_PI / 4) - min_sin));
      // Both lines must look like paint (ridges), not one-sided edges; see flank_balance.
      const double c_ridge =
          options.full_ridge_fraction > 0.0
              ? clamp01(std::min(a.flank_balance, b.flank_balance) / options.full_ridge_fraction)
              : 1.0;
      mp.confidence =
          std::sqrt(c_len) * std::sqrt(c_contrast) * std::sqrt(c_angle) * std::sqrt(c_ridge);
      candidates.push_back(mp);
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const MarkingPoint& a, const MarkingPoint& b) {
    return a.confidence > b.confidence;
  });
  std::vector<MarkingPoint> kept;
  const double nms = options.nms_radius_m * px;
  for (const MarkingPoint& c : candidates) {
    bool suppressed = false;
    for (const MarkingPoint& k : kept)
      if ((k.position_px - c.position_px).norm() < nms) suppressed = true;
    if (!suppressed) kept.push_back(c);
  }
  return kept;
}

}  // namespace vipsodom::perception
