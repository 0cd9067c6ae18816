#include "vipsodom/perception/marking_lines.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "paint_sampling.h"
#include "slot_detector_yaml_util.h"

namespace vipsodom::perception {

MarkingLineOptions MarkingLineOptions::fromYaml(const YAML::Node& node,
                                                const std::string& context) {
  MarkingLineOptions o;
  detail::readNumericOptions(node, context,
                             {{"ground_window_m", &o.ground_window_m},
                              {"min_relative_contrast", &o.min_relative_contrast},
                              {"min_absolute_contrast", &o.min_absolute_contrast},
                              {"min_line_width_m", &o.min_line_width_m},
                              {"max_line_width_m", &o.max_line_width_m},
                              {"min_segment_length_m", &o.min_segment_length_m},
                              {"min_stub_length_m", &o.min_stub_length_m},
                              {"max_line_gap_m", &o.max_line_gap_m},
                              {"merge_angle_deg", &o.merge_angle_deg},
                              {"merge_offset_m", &o.merge_offset_m},
                              {"merge_gap_m", &o.merge_gap_m},
                              {"min_coverage", &o.min_coverage},
                              {"min_flank_balance", &o.min_flank_balance},
                              {"min_stem_length_m", &o.min_stem_length_m},
                              {"weak_contrast_factor", &o.weak_contrast_factor}});
  return o;
}

namespace {

int oddSize(double size_px) {
  return std::max(3, 2 * static_cast<int>(std::lround(size_px / 2)) + 1);
}

// One Zhang-Suen sub-iteration; returns whether a pixel was removed. `img` holds 0/1.
bool thinningPass(cv::Mat& img, int pass) {
  cv::Mat marker = cv::Mat::zeros(img.size(), CV_8U);
  for (int y = 1; y < img.rows - 1; ++y) {
    const uchar* above = img.ptr<uchar>(y - 1);
    const uchar* row = img.ptr<uchar>(y);
    const uchar* below = img.ptr<uchar>(y + 1);
    for (int x = 1; x < img.cols - 1; ++x) {
      if (!row[x]) continue;
      // Neighbours clockwise from north: p2..p9.
      const int p2 = above[x], p3 = above[x + 1], p4 = row[x + 1], p5 = below[x + 1];
      const int p6 = below[x], p7 = below[x - 1], p8 = row[x - 1], p9 = above[x - 1];
      const int neighbours = p2 + p3 + p4 + p5 + p6 + p7 + p8 + p9;
      if (neighbours < 2 || neighbours > 6) continue;
      const int transitions = (!p2 && p3) + (!p3 && p4) + (!p4 && p5) + (!p5 && p6) + (!p6 && p7) +
                              (!p7 && p8) + (!p8 && p9) + (!p9 && p2);
      if (transitions != 1) continue;
      const bool remove = pass == 0 ? (p2 * p4 * p6 == 0 && p4 * p6 * p8 == 0)
                                    : (p2 * p4 * p8 == 0 && p2 * p6 * p8 == 0);
      if (remove) marker.at<uchar>(y, x) = 1;
    }
  }
  img &= ~marker;
  return cv::countNonZero(marker) > 0;
}

struct WorkingSegment {
  Eigen::Vector2d p0, p1;
  double weight;  // length, for weighted merging
};

// Merges collinear, overlapping or nearly touching pieces (Hough returns many per stroke).
// Whether the segment s0-s1 lies on the line of m0-m1 (direction within max_angle_rad, both
// ends within max_offset_px of it) and overlaps it or comes within max_gap_px of its ends.
bool collinearAndClose(const Eigen::Vector2d& m0, const Eigen::Vector2d& m1,
                       const Eigen::Vector2d& s0, const Eigen::Vector2d& s1, double max_angle_rad,
                       double max_offset_px, double max_gap_px) {
  const Eigen::Vector2d dm = (m1 - m0).normalized();
  const Eigen::Vector2d ds = (s1 - s0).normalized();
  if (std::abs(dm.x() * ds.y() - dm.y() * ds.x()) > std::sin(max_angle_rad)) return false;
  const Eigen::Vector2d nm(-dm.y(), dm.x());
  if (std::abs(nm.dot(s0 - m0)) > max_offset_px || std::abs(nm.dot(s1 - m0)) > max_offset_px)
    return false;
  const double t0 = dm.dot(s0 - m0), t1 = dm.dot(s1 - m0);
  return std::min(t0, t1) <= (m1 - m0).norm() + max_gap_px && std::max(t0, t1) >= -max_gap_px;
}

std::vector<WorkingSegment> mergeCollinear(std::vector<WorkingSegment> segments,
                                           double max_angle_rad, double max_offset_px,
                                           double max_gap_px) {
  bool merged_any = true;
  while (merged_any) {
    merged_any = false;
    std::sort(segments.begin(), segments.end(),
              [](const WorkingSegment& a, const WorkingSegment& b) { return a.weight > b.weight; });
    std::vector<WorkingSegment> out;
    for (const WorkingSegment& s : segments) {
      bool absorbed = false;
      for (WorkingSegment& m : out) {
        if (!collinearAndClose(m.p0, m.p1, s.p0, s.p1, max_angle_rad, max_offset_px, max_gap_px))
          continue;
        const Eigen::Vector2d dm = (m.p1 - m.p0).normalized();
        const Eigen::Vector2d ds = (s.p1 - s.p0).normalized();
        // Weighted line through both: direction from the heavier one, offset averaged.
        const double w = m.weight + s.weight;
        const Eigen::Vector2d centre_s = 0.5 * (s.p0 + s.p1);
        const Eigen::Vector2d dir =
            (m.weight * dm + s.weight * (ds.dot(dm) < 0 ? -ds : ds)).normalized();
        const Eigen::Vector2d normal(-dir.y(), dir.x());
        const double offset = (m.weight * normal.dot(m.p0) + s.weight * normal.dot(centre_s)) / w;
        double t_min = std::min({dir.dot(m.p0), dir.dot(m.p1), dir.dot(s.p0), dir.dot(s.p1)});
        double t_max = std::max({dir.dot(m.p0), dir.dot(m.p1), dir.dot(s.p0), dir.dot(s.p1)});
        m.p0 = t_min * dir + offset * normal;
        m.p1 = t_max * dir + offset * normal;
        m.weight = w;
        absorbed = true;
        merged_any = true;
        break;
      }
      if (!absorbed) out.push_back(s);
    }
    segments = std::move(out);
  }
  return segments;
}

// Centre line, width and contrast of the stroke around a segment, from its cross-sections:
// per 1 px step along the segment, the contrast-weighted centre and the paint width across
// it. Cross-sections much wider than the median are where another line crosses or joins
// (a T or L junction, a box corner) and are left out, so a short stub next to a junction
// gets its own width and direction instead of the crossing line's. The centre line is the
// weighted least-squares line through the remaining centres (sub-pixel, and free of the
// offset bias of the discrete skeleton).
bool refitSegment(const MarkingImages& images, double band_px, MarkingLineSegment& seg) {
  const Eigen::Vector2d dir = seg.direction();
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  const double len = seg.length();
  if (len < 1.0) return false;
  const int bins = static_cast<int>(std::floor(len)) + 1;
  struct Section {
    double weight = 0, weighted_offset = 0, contrast = 0;
    int count = 0;
  };
  std::vector<Section> sections(bins);
  const int x0 =
      std::max(0, static_cast<int>(std::floor(std::min(seg.p0.x(), seg.p1.x()) - band_px)));
  const int x1 = std::min(images.mask.cols - 1,
                          static_cast<int>(std::ceil(std::max(seg.p0.x(), seg.p1.x()) + band_px)));
  const int y0 =
      std::max(0, static_cast<int>(std::floor(std::min(seg.p0.y(), seg.p1.y()) - band_px)));
  const int y1 = std::min(images.mask.rows - 1,
                          static_cast<int>(std::ceil(std::max(seg.p0.y(), seg.p1.y()) + band_px)));
  for (int y = y0; y <= y1; ++y) {
    const uchar* m = images.mask.ptr<uchar>(y);
    const float* r = images.relative.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      if (!m[x]) continue;
      const Eigen::Vector2d d = Eigen::Vector2d(x, y) - seg.p0;
      const double t = d.dot(dir), n = d.dot(normal);
      if (t < 0 || t > len || std::abs(n) > band_px) continue;
      Section& s = sections[std::min(bins - 1, static_cast<int>(t))];
      const double w = std::max(1e-3, static_cast<double>(r[x]));
      s.weight += w;
      s.weighted_offset += w * n;
      s.contrast += r[x];
      ++s.count;
    }
  }
  // A pixel row at an oblique angle hits a 1 px bin about (|cos| + |sin|) times per unit
  // width; the count per bin is the width up to that factor.
  const double pixels_per_width = std::abs(dir.x()) + std::abs(dir.y());
  std::vector<double> widths;
  for (const Section& s : sections)
    if (s.count > 0) widths.push_back(s.count / pixels_per_width);
  if (widths.size() < 3) return false;
  std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
  const double median_width = widths[widths.size() / 2];
  double sw = 0, st = 0, sn = 0, stt = 0, stn = 0, contrast = 0, width_sum = 0;
  int used = 0, pixels = 0;
  for (int b = 0; b < bins; ++b) {
    const Section& s = sections[b];
    if (s.count == 0 || s.count / pixels_per_width > 1.5 * median_width + 1.0) continue;
    const double t = b + 0.5, n = s.weighted_offset / s.weight, w = s.weight;
    sw += w;
    st += w * t;
    sn += w * n;
    stt += w * t * t;
    stn += w * t * n;
    contrast += s.contrast;
    pixels += s.count;
    width_sum += s.count / pixels_per_width;
    ++used;
  }
  if (used < 3) return false;
  // n = a + b t, weighted least squares.
  const double var_t = stt / sw - (st / sw) * (st / sw);
  double b = 0.0;
  if (var_t > 1e-6) b = (stn / sw - (st / sw) * (sn / sw)) / var_t;
  const double a = sn / sw - b * st / sw;
  const Eigen::Vector2d q0 = seg.p0 + a * normal;
  const Eigen::Vector2d q1 = seg.p0 + len * dir + (a + b * len) * normal;
  seg.p0 = q0;
  seg.p1 = q1;
  seg.width_px = width_sum / used;
  seg.relative_contrast = contrast / pixels;
  // Fraction of the centre line on paint: a real stroke is continuous, a line that Hough
  // assembled from texture (grass, gravel, bricks) is not.
  const Eigen::Vector2d new_dir = seg.direction();
  const Eigen::Vector2d new_normal(-new_dir.y(), new_dir.x());
  int on_paint = 0, samples = 0;
  for (double t = 0.0; t <= seg.length(); t += 1.0, ++samples) {
    bool hit = false;
    for (double off : {0.0, -1.5, 1.5})
      hit = hit || detail::maskAt(images.mask, seg.p0 + t * new_dir + off * new_normal);
    on_paint += hit;
  }
  seg.coverage = samples > 0 ? static_cast<double>(on_paint) / samples : 0.0;

  // Paint is a ridge: darker ground on both sides. The boundary between a bright and a
  // dark area (a kerb, a shadow edge, grass against concrete) also passes the top-hat
  // threshold on its bright side but has ground on one side only.
  const double flank = 0.5 * seg.width_px + std::max(2.0, 0.5 * seg.width_px);
  // Per cross-section (robust to the stretches where a crossing line or a neighbour is
  // on one flank): a ridge when the smaller rise is at least a third of the larger one.
  int ridge = 0, flank_samples = 0;
  auto grey = [&](const Eigen::Vector2d& p, double& value) {
    return detail::greyAt(images.gray, images.valid, p, value);
  };
  // The ends are left out: at a junction a flank lies on the crossing line.
  const double end_skip = std::min(seg.width_px, 0.25 * seg.length());
  for (double t = end_skip; t <= seg.length() - end_skip; t += 1.0) {
    const Eigen::Vector2d c = seg.p0 + t * new_dir;
    double vc, vl, vr;
    if (!grey(c, vc) || !grey(c + flank * new_normal, vl) || !grey(c - flank * new_normal, vr))
      continue;
    ++flank_samples;
    const double low = std::min(vc - vl, vc - vr), high = std::max(vc - vl, vc - vr);
    if (high > 0 && low >= high / 3.0) ++ridge;
  }
  seg.flank_balance = flank_samples > 0 ? static_cast<double>(ridge) / flank_samples : 0.0;
  return true;
}

// Stems that thinning loses or bends: a short, thick stem leaving a line (the stem of a
// compact T, the separator stub of a worn T) thins to a spur that is too short or points
// the wrong way. Here the stem is found on the paint instead. Along each side of `line`,
// just outside its stroke, runs of paint as wide as a line are where something leaves it;
// from the run's centre on the line a fan of rays (30-150 deg) measures how far the paint
// reaches beyond the stroke, and the stem's direction is the middle of the fan's plateau
// (the longest single ray would be the stem's diagonal, biased by its width). The stem
// segment then gets the same cross-section refit and checks as any other line.
std::vector<MarkingLineSegment> findStems(const MarkingImages& images,
                                          const MarkingLineSegment& line, double px,
                                          const MarkingLineOptions& options, double band) {
  std::vector<MarkingLineSegment> stems;
  const Eigen::Vector2d d = line.direction();
  const Eigen::Vector2d n(-d.y(), d.x());
  const double half_width = 0.5 * line.width_px;
  const double len = line.length();
  const double min_run = options.min_line_width_m * px;
  const double max_run = 3.0 * options.max_line_width_m * px;
  const double min_stem = options.min_stem_length_m * px;
  for (double side : {1.0, -1.0}) {
    std::vector<std::pair<double, double>> runs;
    double run_start = -1.0;
    for (double t = 0.0; t <= len + 1.0; t += 1.0) {
      const Eigen::Vector2d c = line.p0 + std::min(t, len) * d;
      const bool present = t <= len &&
                           detail::maskAt(images.mask, c + side * (half_width + 2.0) * n) &&
                           detail::maskAt(images.mask, c + side * (half_width + 4.0) * n);
      if (present && run_start < 0.0) run_start = t;
      if (!present && run_start >= 0.0) {
        runs.emplace_back(run_start, t - 1.0);
        run_start = -1.0;
      }
    }
    for (const auto& [t0, t1] : runs) {
      if (t1 - t0 + 1.0 < min_run || t1 - t0 + 1.0 > max_run) continue;
      const Eigen::Vector2d origin = line.p0 + 0.5 * (t0 + t1) * d;
      constexpr int kRays = 61;  // 30 to 150 deg in 2 deg steps
      std::array<double, kRays> beyond{};
      for (int k = 0; k < kRays; ++k) {
        const double angle = (30.0 + 2.0 * k) * M_PI / 180.0;
        const Eigen::Vector2d r = std::cos(angle) * d + side * std::sin(angle) * n;
        beyond[k] =
            detail::paintRun(images.mask, origin, r, options.max_line_gap_m * px, 2.0 * px) -
            half_width / std::sin(angle);
      }
      const double reach = *std::max_element(beyond.begin(), beyond.end());
      if (reach < min_stem) continue;
      const double angle =
          (30.0 + 2.0 * detail::plateauMiddle(beyond.data(), kRays, 0.85)) * M_PI / 180.0;
      const Eigen::Vector2d r = std::cos(angle) * d + side * std::sin(angle) * n;
      const double start = half_width / std::sin(angle);
      MarkingLineSegment stem;
      stem.p0 = origin + start * r;
      stem.p1 = origin + (start + reach) * r;
      if (!refitSegment(images, band, stem)) continue;
      stems.push_back(stem);
    }
  }
  return stems;
}

}  // namespace

cv::Mat thinBinaryMask(const cv::Mat& mask) {
  if (mask.type() != CV_8U) throw std::invalid_argument("thinBinaryMask: expected a CV_8U mask");
  cv::Mat img;
  cv::threshold(mask, img, 0, 1, cv::THRESH_BINARY);
  // Clear the border so the 3x3 neighbourhood is always inside.
  img.row(0).setTo(0);
  img.row(img.rows - 1).setTo(0);
  img.col(0).setTo(0);
  img.col(img.cols - 1).setTo(0);
  bool changed = true;
  while (changed) {
    changed = thinningPass(img, 0);
    changed = thinningPass(img, 1) || changed;
  }
  return img * 255;
}

MarkingImages extractMarkingImages(const cv::Mat& bev_image, double metres_per_pixel,
                                   const MarkingLineOptions& options) {
  MarkingImages out;
  cv::Mat valid_color;
  if (bev_image.channels() == 3) {
    cv::cvtColor(bev_image, out.gray, cv::COLOR_BGR2GRAY);
    cv::Mat max_channel;
    cv::Mat channels[3];
    cv::split(bev_image, channels);
    cv::max(channels[0], channels[1], max_channel);
    cv::max(max_channel, channels[2], max_channel);
    valid_color = max_channel;
  } else if (bev_image.channels() == 1) {
    out.gray = bev_image.clone();
    valid_color = out.gray;
  } else {
    throw std::invalid_argument("slot detector: expected a grey or BGR image, got " +
                                std::to_string(bev_image.channels()) + " channels");
  }
  if (out.gray.depth() != CV_8U)
    throw std::invalid_argument("slot detector: expected an 8-bit image");
  // The ego vehicle and the area outside the cameras' view are black in a stitched BEV;
  // their borders must not become markings.
  cv::threshold(valid_color, out.valid, 8, 255, cv::THRESH_BINARY);
  const int border = oddSize(0.1 / metres_per_pixel);
  cv::erode(out.valid, out.valid,
            cv::getStructuringElement(cv::MORPH_RECT, cv::Size(border, border)));

  cv::Mat gray_f;
  out.gray.convertTo(gray_f, CV_32F);
  cv::GaussianBlur(gray_f, gray_f, cv::Size(0, 0), std::max(0.7, 0.012 / metres_per_pixel));
  // Ground brightness: a median over a window several line widths wide, so that paint
  // (a minority of the window even at junctions) and ground texture do not bias it. The
  // black area is filled with the typical ground value so that it does not darken it.
  const int k = oddSize(options.ground_window_m / metres_per_pixel);
  cv::Mat gray_smooth;
  gray_f.convertTo(gray_smooth, CV_8U);
  const double fill = cv::mean(out.gray, out.valid)[0];
  gray_smooth.setTo(cv::Scalar(fill), ~out.valid);
  cv::Mat ground8;
  cv::medianBlur(gray_smooth, ground8, k);
  cv::Mat ground;
  ground8.convertTo(ground, CV_32F);
  ground.setTo(0.0f, ~out.valid);
  out.tophat = gray_f - ground;
  cv::max(out.tophat, 0.0, out.tophat);
  out.tophat.setTo(0.0f, ~out.valid);
  out.relative = out.tophat / (ground + 20.0f);

  cv::Mat strong =
      (out.relative > options.min_relative_contrast) & (out.tophat > options.min_absolute_contrast);
  strong &= out.valid;
  // Hysteresis (as in Canny's edge linking): paint that fades (worn near a corner, in shadow,
  // blurred far from the cameras) is kept down to weak_contrast_factor of both thresholds
  // where it is connected to paint above them; weak patches on their own stay out.
  if (options.weak_contrast_factor < 1.0) {
    cv::Mat weak = (out.relative > options.weak_contrast_factor * options.min_relative_contrast) &
                   (out.tophat > options.weak_contrast_factor * options.min_absolute_contrast);
    weak &= out.valid;
    cv::Mat labels;
    const int count = cv::connectedComponents(weak, labels, 8, CV_32S);
    std::vector<uchar> seeded(count, 0);
    for (int y = 0; y < labels.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      const uchar* st = strong.ptr<uchar>(y);
      for (int x = 0; x < labels.cols; ++x)
        if (st[x]) seeded[l[x]] = 1;
    }
    for (int y = 0; y < labels.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      uchar* st = strong.ptr<uchar>(y);
      for (int x = 0; x < labels.cols; ++x)
        if (l[x] > 0 && seeded[l[x]]) st[x] = 255;
    }
  }
  // Remove speckle narrower than a thin line.
  const int speckle =
      std::max(1, static_cast<int>(std::lround(options.min_line_width_m / metres_per_pixel)));
  if (speckle >= 2) {
    cv::morphologyEx(strong, strong, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(speckle, speckle)));
  }
  out.mask = strong;
  return out;
}

std::vector<MarkingLineSegment> extractMarkingLines(const MarkingImages& images,
                                                    double metres_per_pixel,
                                                    const MarkingLineOptions& options) {
  const double px = 1.0 / metres_per_pixel;
  // Hough on the one-pixel centre lines: on the full strokes it would also return the
  // slanted chords across every wide stroke.
  const cv::Mat skeleton = thinBinaryMask(images.mask);
  std::vector<cv::Vec4i> raw;
  // Hough looks for pieces down to the stub length; those shorter than the segment length
  // are kept as stubs (see MarkingLineSegment::is_stub).
  const double min_len = std::min(options.min_segment_length_m, options.min_stub_length_m) * px;
  const double min_full_len = options.min_segment_length_m * px;
  // Thresholds rounded, not truncated: a scale like 10 m / 600 px must not flip them.
  cv::HoughLinesP(skeleton, raw, 1.0, CV_PI / 180.0,
                  std::max(8, static_cast<int>(std::lround(min_len * 0.5))), min_len * 0.6,
                  options.max_line_gap_m * px);
  std::vector<WorkingSegment> pieces;
  for (const cv::Vec4i& l : raw) {
    WorkingSegment s{Eigen::Vector2d(l[0], l[1]), Eigen::Vector2d(l[2], l[3]), 0.0};
    s.weight = (s.p1 - s.p0).norm();
    pieces.push_back(s);
  }
  pieces = mergeCollinear(std::move(pieces), options.merge_angle_deg * CV_PI / 180.0,
                          options.merge_offset_m * px, options.merge_gap_m * px);

  std::vector<MarkingLineSegment> segments;
  const double band = 0.5 * options.max_line_width_m * px + 1.0;
  // The checks every refitted segment must pass to count as a painted line.
  auto passes = [&](const MarkingLineSegment& seg) {
    return seg.width_px >= options.min_line_width_m * px &&
           seg.width_px <= options.max_line_width_m * px && seg.coverage >= options.min_coverage &&
           seg.flank_balance >= options.min_flank_balance;
  };
  for (const WorkingSegment& piece : pieces) {
    MarkingLineSegment seg;
    seg.p0 = piece.p0;
    seg.p1 = piece.p1;
    if (seg.length() < min_len) continue;
    if (!refitSegment(images, band, seg) || !passes(seg)) continue;
    seg.is_stub = seg.length() < min_full_len;
    segments.push_back(seg);
  }
  if (options.min_stem_length_m > 0.0) {
    const size_t found = segments.size();
    for (size_t k = 0; k < found; ++k) {
      if (segments[k].is_stub) continue;
      for (MarkingLineSegment& stem : findStems(images, segments[k], px, options, band)) {
        if (!passes(stem)) continue;
        // A stem that is already a segment (same line, overlapping) adds nothing.
        const bool known =
            std::any_of(segments.begin(), segments.end(), [&](const MarkingLineSegment& o) {
              return collinearAndClose(o.p0, o.p1, stem.p0, stem.p1,
                                       options.merge_angle_deg * CV_PI / 180.0,
                                       options.merge_offset_m * px, 0.0);
            });
        if (known) continue;
        stem.is_stub = stem.length() < min_full_len;
        segments.push_back(stem);
      }
    }
  }
  return segments;
}

}  // namespace vipsodom::perception
