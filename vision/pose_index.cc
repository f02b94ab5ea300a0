#include "vision/pose_index.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vision/projection.h"

namespace posedb::vision {
namespace {

constexpr double kPi = std::numbers::pi;

// A rigid (or mirrored) placement of one template's rest frame in another's.
struct Placement {
  double theta = 0;     // rotation about the source centroid (rad)
  bool mirror = false;  // x -> -x about the source centroid first
};

// The working state of one pose while the index is built.
struct Work {
  PoseTemplate t;
  cv::Mat blurred;       // the cropped mask as float, Gaussian-blurred (sigma 1 px)
  double radius_mm = 0;  // largest distance of the outline from the centroid
  cv::Mat inner_dt;      // distance (template px) to the nearest inner edge, in crop pixels
  cv::Mat height;        // crop-sized heights in mm (empty without a height map)
};

// Template crop pixel (continuous) of rest point p_R.
Eigen::Vector2d CropPixelOf(const PoseTemplate& t, const Eigen::Vector2d& p_R) {
  return {t.origin_px.x() + p_R.x() * t.px_per_mm, t.origin_px.y() - p_R.y() * t.px_per_mm};
}

// The source template `src` placed by `place` so that its centroid lands on `dst`'s, drawn into
// a square canvas of side `side` px at dst's scale centred on dst's centroid: binary (0/255),
// from the blurred mask with bilinear sampling, so render staircases do not count as shape.
cv::Mat DrawPlaced(const Work& src, const PoseTemplate& dst, const Placement& place, int side) {
  const double s = dst.px_per_mm;
  // canvas continuous px p -> dst rest: r = c_dst + (p - side/2) * (1/s, -1/s)
  // dst rest r -> src rest: q = c_src + M^-1 R(-theta) (r - c_dst)
  const double c = std::cos(-place.theta);
  const double sn = std::sin(-place.theta);
  Eigen::Matrix2d A_rest;                   // canvas px offset -> src rest offset
  A_rest << c / s, sn / s, sn / s, -c / s;  // R(-theta) * diag(1/s, -1/s)
  if (place.mirror) A_rest.row(0) *= -1;
  // src rest -> src crop px: u = u0 + x s_src, v = v0 - y s_src
  const double ss = src.t.px_per_mm;
  Eigen::Matrix2d A;  // canvas px -> src crop px
  A.row(0) = ss * A_rest.row(0);
  A.row(1) = -ss * A_rest.row(1);
  const Eigen::Vector2d centre(side / 2.0, side / 2.0);
  const Eigen::Vector2d src_c = CropPixelOf(src.t, src.t.centroid_R);
  const Eigen::Vector2d b = src_c - A * centre;
  // OpenCV samples with pixel centres at integers.
  const Eigen::Vector2d half(0.5, 0.5);
  const Eigen::Vector2d b_cv = A * half + b - half;
  cv::Mat M = (cv::Mat_<double>(2, 3) << A(0, 0), A(0, 1), b_cv.x(), A(1, 0), A(1, 1), b_cv.y());
  cv::Mat out;
  cv::warpAffine(src.blurred, out, M, cv::Size(side, side), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, 0);
  cv::Mat binary;
  cv::compare(out, 0.5, binary, cv::CMP_GT);
  return binary;
}

// The width (template px) of the widest region where two binary canvases differ.
double DifferenceWidthPx(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::bitwise_xor(a, b, diff);
  if (cv::countNonZero(diff) == 0) return 0;
  cv::Mat dist;
  cv::distanceTransform(diff, dist, cv::DIST_L2, cv::DIST_MASK_5);
  double max_dist = 0;
  cv::minMaxLoc(dist, nullptr, &max_dist);
  return std::max(0.0, 2 * max_dist - 1);
}

int CanvasSide(const Work& a, const Work& b) {
  const double r = std::max(a.radius_mm, b.radius_mm) * a.t.px_per_mm;
  return 2 * static_cast<int>(std::ceil(r)) + 8;
}

// Candidate rotations taking src's silhouette onto dst's: from the phase of dst's orientation
// order (c_k of a rotated shape is exp(i k theta) c_k), every k-th of a turn.
std::vector<double> AlignmentAngles(const PoseTemplate& dst, const ComplexMoments& src_c) {
  const int k = dst.orientation_order;
  if (k <= 0) return {0.0};
  const double base = (std::arg(dst.moments[k]) - std::arg(src_c[k])) / k;
  std::vector<double> angles;
  for (int n = 0; n < k; ++n) angles.push_back(WrapPi(base + 2 * kPi * n / k));
  return angles;
}

ComplexMoments Mirrored(const ComplexMoments& c) {
  ComplexMoments m;
  for (int k = 0; k <= kMaxMomentOrder; ++k) m[k] = (k % 2 ? -1.0 : 1.0) * std::conj(c[k]);
  return m;
}

// The smallest difference width (template px) of src placed onto dst over the candidates.
double BestDifferencePx(const Work& dst, const Work& src, bool mirror, double* best_theta) {
  const int side = CanvasSide(dst, src);
  const cv::Mat target = DrawPlaced(dst, dst.t, Placement{}, side);
  const ComplexMoments src_c = mirror ? Mirrored(src.t.moments) : src.t.moments;
  double best = std::numeric_limits<double>::infinity();
  for (double theta : AlignmentAngles(dst.t, src_c)) {
    const double width = DifferenceWidthPx(target, DrawPlaced(src, dst.t, {theta, mirror}, side));
    if (width < best) {
      best = width;
      if (best_theta) *best_theta = theta;
    }
  }
  return best;
}

// Whether rotating the silhouette by `angle` maps it onto itself.
bool InvariantUnder(const Work& w, double angle) {
  const int side = CanvasSide(w, w);
  const cv::Mat target = DrawPlaced(w, w.t, Placement{}, side);
  return DifferenceWidthPx(target, DrawPlaced(w, w.t, {angle, false}, side)) < kEqualWidthPx;
}

// Whether rotating the height map by `angle` about the centroid maps it onto itself: regions
// that differ by more than 0.3 mm (plus 2 % of the top) must all be render-quantisation thin.
bool HeightInvariantUnder(const Work& w, double angle) {
  const PoseTemplate& t = w.t;
  const Eigen::Vector2d c = CropPixelOf(t, t.centroid_R);
  cv::Mat R = cv::getRotationMatrix2D(
      cv::Point2f(static_cast<float>(c.x() - 0.5), static_cast<float>(c.y() - 0.5)),
      angle * 180 / kPi, 1.0);
  // getRotationMatrix2D turns counter-clockwise on screen (y down), which is a rest-frame
  // rotation by +angle (y up) as well.
  cv::Mat rotated;
  cv::warpAffine(w.height, rotated, R, w.height.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  double top = 0;
  cv::minMaxLoc(w.height, nullptr, &top);
  cv::Mat diff = cv::abs(rotated - w.height);
  cv::Mat differs;
  cv::compare(diff, 0.3 + 0.02 * top, differs, cv::CMP_GT);
  if (cv::countNonZero(differs) == 0) return true;
  cv::Mat dist;
  cv::distanceTransform(differs, dist, cv::DIST_L2, cv::DIST_MASK_5);
  double widest = 0;
  cv::minMaxLoc(dist, nullptr, &widest);
  return 2 * widest - 1 < kEqualWidthPx;
}

// The largest divisor of the silhouette's order under which the height map is invariant too.
int VisibleOrder(const Work& w) {
  const int n = w.t.silhouette_order;
  if (w.height.empty()) return n;
  if (n == 0) {
    return HeightInvariantUnder(w, 2 * kPi / 13) && HeightInvariantUnder(w, 2 * kPi / 29) ? 0 : 1;
  }
  for (int d = n; d >= 2; --d) {
    if (n % d == 0 && HeightInvariantUnder(w, 2 * kPi / d)) return d;
  }
  return 1;
}

int SymmetryOrder(const Work& w, int max_order) {
  const PoseTemplate& t = w.t;
  const double r = std::max(w.radius_mm, 1e-9);
  auto normalized = [&](int m) { return std::abs(t.moments[m]) / (t.area_mm2 * std::pow(r, m)); };
  // Screen by moments (an N-fold symmetric shape has c_m = 0 unless N divides m), confirm by
  // drawing.
  auto screen = [&](int n) {
    for (int m = 2; m <= kMaxMomentOrder; ++m) {
      if (n > 0 && m % n == 0) continue;
      if (normalized(m) > 0.02) return false;
    }
    return true;
  };
  if (screen(0) && InvariantUnder(w, 2 * kPi / 13) && InvariantUnder(w, 2 * kPi / 29)) return 0;
  for (int n = std::min(max_order, kMaxMomentOrder); n >= 2; --n) {
    if (screen(n) && InvariantUnder(w, 2 * kPi / n)) return n;
  }
  return 1;
}

// The lowest multiple of the symmetry order whose moment is strong enough to carry the angle.
int OrientationOrder(const Work& w) {
  const PoseTemplate& t = w.t;
  if (t.silhouette_order == 0) return 0;
  const int n = t.silhouette_order;
  const double r = std::max(w.radius_mm, 1e-9);
  double strongest = 0;
  std::vector<std::pair<int, double>> orders;
  for (int k = std::max(2, n); k <= kMaxMomentOrder; k += n) {
    if (k % n != 0) continue;
    const double v = std::abs(t.moments[k]) / (t.area_mm2 * std::pow(r, k));
    orders.emplace_back(k, v);
    strongest = std::max(strongest, v);
  }
  for (const auto& [k, v] : orders) {
    if (v >= 0.3 * strongest) return k;
  }
  return orders.empty() ? std::max(2, n) : orders.front().first;
}

core::Status CheckRenders(const PoseRenders& r) {
  const std::string pose = "pose " + std::to_string(r.pose_index);
  if (r.mask.empty() || r.mask.pixels.size() != static_cast<size_t>(r.mask.width) * r.mask.height) {
    return core::InvalidArgumentError("bad_render", pose + " has no mask render");
  }
  if (!(r.px_per_mm > 0) || !std::isfinite(r.px_per_mm) || !r.origin_px.allFinite()) {
    return core::InvalidArgumentError("bad_render", pose + " has no valid render scale");
  }
  if (!r.shaded.empty() && (r.shaded.width != r.mask.width || r.shaded.height != r.mask.height)) {
    return core::InvalidArgumentError("bad_render", pose + ": shaded and mask sizes differ");
  }
  return core::OkStatus();
}

// The underside over the cropped mask, or none where the part stands on the table throughout
// (within 0.05 mm: the render's rounding).
core::Status CropUnderside(const PoseRenders& r, const cv::Rect& crop, PoseTemplate* t) {
  if (r.bottom.empty() || t->height_cmm.empty()) return core::OkStatus();
  if (r.bottom.size() != r.mask.pixels.size()) {
    return core::InvalidArgumentError(
        "bad_render", "pose " + std::to_string(r.pose_index) + ": underside and mask sizes differ");
  }
  constexpr std::uint16_t kOnTableCmm = 5;
  std::vector<std::uint16_t> bottom(static_cast<size_t>(crop.area()), 0);
  bool lifted = false;
  for (int j = 0; j < crop.height; ++j) {
    for (int i = 0; i < crop.width; ++i) {
      const size_t k = static_cast<size_t>(j) * crop.width + i;
      if (!t->mask[k]) continue;
      const std::uint16_t b = r.bottom[static_cast<size_t>(crop.y + j) * r.mask.width + crop.x + i];
      bottom[k] = std::min(b, t->height_cmm[k]);
      lifted = lifted || bottom[k] > kOnTableCmm;
    }
  }
  if (lifted) t->bottom_cmm = std::move(bottom);
  return core::OkStatus();
}

// The gaps over the cropped mask, each inside its column ([bottom, height]), or none where no
// column has one.
core::Status CropGaps(const PoseRenders& r, const cv::Rect& crop, PoseTemplate* t) {
  if (r.gap_low.empty() || r.gap_high.empty() || t->height_cmm.empty()) return core::OkStatus();
  if (r.gap_low.size() != r.mask.pixels.size() || r.gap_high.size() != r.mask.pixels.size()) {
    return core::InvalidArgumentError(
        "bad_render", "pose " + std::to_string(r.pose_index) + ": gap and mask sizes differ");
  }
  std::vector<std::uint16_t> low(static_cast<size_t>(crop.area()), 0);
  std::vector<std::uint16_t> high(low.size(), 0);
  bool any = false;
  for (int j = 0; j < crop.height; ++j) {
    for (int i = 0; i < crop.width; ++i) {
      const size_t k = static_cast<size_t>(j) * crop.width + i;
      if (!t->mask[k]) continue;
      const size_t from = static_cast<size_t>(crop.y + j) * r.mask.width + crop.x + i;
      const int bottom = t->bottom_cmm.empty() ? 0 : t->bottom_cmm[k];
      const int lo = std::max<int>(r.gap_low[from], bottom);
      const int hi = std::min<int>(r.gap_high[from], t->height_cmm[k]);
      if (r.gap_low[from] == 0 || lo >= hi) continue;
      low[k] = static_cast<std::uint16_t>(lo);
      high[k] = static_cast<std::uint16_t>(hi);
      any = true;
    }
  }
  if (any) {
    t->gap_low_cmm = std::move(low);
    t->gap_high_cmm = std::move(high);
  }
  return core::OkStatus();
}

core::Result<Work> BuildPose(const PoseRenders& r, const IndexOptions& options) {
  POSEDB_RETURN_IF_ERROR(CheckRenders(r));
  Work w;
  PoseTemplate& t = w.t;
  t.pose_index = r.pose_index;
  t.X_RM = r.X_RM;
  t.symmetry_class = r.symmetry_class;
  t.top_height_mm = r.top_height_mm;
  t.px_per_mm = r.px_per_mm;
  const cv::Mat full(r.mask.height, r.mask.width, CV_8UC1,
                     const_cast<uint8_t*>(r.mask.pixels.data()));
  const cv::Rect box = cv::boundingRect(full);
  if (box.area() == 0) {
    return core::InvalidArgumentError(
        "bad_render", "pose " + std::to_string(r.pose_index) + " has an empty mask");
  }
  // Crop with a border of 2 px (the outline needs background around it).
  const cv::Rect crop =
      (box + cv::Size(4, 4) - cv::Point(2, 2)) & cv::Rect(0, 0, full.cols, full.rows);
  cv::Mat mask01;
  cv::compare(full(crop), 0, mask01, cv::CMP_GT);
  mask01 /= 255;
  t.mask_width = crop.width;
  t.mask_height = crop.height;
  t.mask.assign(static_cast<size_t>(crop.area()), 0);
  for (int j = 0; j < crop.height; ++j) {
    std::copy(mask01.ptr<uint8_t>(j), mask01.ptr<uint8_t>(j) + crop.width,
              t.mask.begin() + static_cast<long>(j) * crop.width);
  }
  t.origin_px = r.origin_px - Eigen::Vector2d(crop.x, crop.y);

  // Moments at the render's scale, then in rest-frame mm (z_R = z_px / s with y up).
  const double s = r.px_per_mm;
  const Silhouette sil = MomentsOfMask(t.mask.data(), t.mask_width, t.mask_height, t.mask_width,
                                       {0, 0}, kMaxMomentOrder);
  t.area_mm2 = sil.area / (s * s);
  t.centroid_R = {(sil.centroid.x() - t.origin_px.x()) / s,
                  (t.origin_px.y() - sil.centroid.y()) / s};
  double scale = s * s;
  for (int k = 0; k <= kMaxMomentOrder; ++k) {
    t.moments[k] = sil.c[k] / scale;
    scale *= s;
  }

  // Outline: length, radius and the per-order edge power.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask01.clone(), contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  const Eigen::Vector2d c_px = sil.centroid;
  for (const auto& contour : contours) {
    std::vector<cv::Point> simplified;
    cv::approxPolyDP(contour, simplified, 0.7, true);
    t.perimeter_mm += cv::arcLength(simplified.size() >= 2 ? simplified : contour, true) / s;
    for (const cv::Point& p : contour) {
      const double d = (Eigen::Vector2d(p.x + 0.5, p.y + 0.5) - c_px).norm() / s;
      w.radius_mm = std::max(w.radius_mm, d + 0.5 / s);
      double power = 1.0 / s;  // each outline pixel stands for ~1 px of length
      for (int k = 0; k <= kMaxMomentOrder; ++k) {
        t.edge_power[k] += power;
        power *= d * d;
      }
    }
  }
  mask01.convertTo(w.blurred, CV_32F);
  cv::GaussianBlur(w.blurred, w.blurred, cv::Size(0, 0), 1.0);

  if (!r.height.empty()) {
    if (r.height.size() != r.mask.pixels.size()) {
      return core::InvalidArgumentError(
          "bad_render", "pose " + std::to_string(r.pose_index) + ": height and mask sizes differ");
    }
    const cv::Mat height(r.mask.height, r.mask.width, CV_16UC1,
                         const_cast<std::uint16_t*>(r.height.data()));
    height(crop).convertTo(w.height, CV_32F, 0.01);
    t.height_cmm.assign(static_cast<size_t>(crop.area()), 0);
    for (int j = 0; j < crop.height; ++j) {
      for (int i = 0; i < crop.width; ++i) {
        const size_t k = static_cast<size_t>(j) * crop.width + i;
        if (t.mask[k]) t.height_cmm[k] = height.at<std::uint16_t>(crop.y + j, crop.x + i);
      }
    }
    t.mean_height_mm = MeanHeightMm(t);
  }
  POSEDB_RETURN_IF_ERROR(CropUnderside(r, crop, &t));
  POSEDB_RETURN_IF_ERROR(CropGaps(r, crop, &t));
  t.silhouette_order = SymmetryOrder(w, options.max_symmetry_order);
  t.symmetry_order = VisibleOrder(w);
  t.orientation_order = OrientationOrder(w);

  // Inner edges: Canny on the shaded render, inside the outline by 3 px.
  if (!r.shaded.empty()) {
    const cv::Mat shaded(r.shaded.height, r.shaded.width, CV_8UC1,
                         const_cast<uint8_t*>(r.shaded.pixels.data()));
    cv::Mat edges;
    cv::Canny(shaded(crop), edges, 10, 30, 3, true);
    cv::Mat inside;
    cv::erode(mask01, inside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
    edges &= inside * 255;
    std::vector<cv::Point> points;
    cv::findNonZero(edges, points);
    const size_t step = std::max<size_t>(1, points.size() / 800);
    for (size_t i = 0; i < points.size(); i += step) {
      t.inner_edges_R.emplace_back(static_cast<float>((points[i].x + 0.5 - t.origin_px.x()) / s),
                                   static_cast<float>((t.origin_px.y() - points[i].y - 0.5) / s));
    }
    cv::Mat not_edges;
    cv::compare(edges, 0, not_edges, cv::CMP_EQ);
    cv::distanceTransform(not_edges, w.inner_dt, cv::DIST_L2, cv::DIST_MASK_5);
  }
  return w;
}

// Mean distance (mm) of src's inner edges, placed onto dst, to dst's inner edges.
double InnerChamferMm(const Work& dst, const Work& src, double theta) {
  if (src.t.inner_edges_R.empty() || dst.inner_dt.empty()) return 0;
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  double sum = 0;
  int count = 0;
  for (const Eigen::Vector2f& q : src.t.inner_edges_R) {
    const Eigen::Vector2d d = q.cast<double>() - src.t.centroid_R;
    const Eigen::Vector2d p_R =
        dst.t.centroid_R + Eigen::Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y());
    const Eigen::Vector2d px = CropPixelOf(dst.t, p_R);
    const int i = static_cast<int>(px.x());
    const int j = static_cast<int>(px.y());
    const double far = 10 * dst.t.px_per_mm;
    const double dist = (i >= 0 && j >= 0 && i < dst.inner_dt.cols && j < dst.inner_dt.rows)
                            ? std::min<double>(dst.inner_dt.at<float>(j, i), far)
                            : far;
    sum += dist / dst.t.px_per_mm;
    ++count;
  }
  return count ? sum / count : 0;
}

bool InnerDistinguishable(const Work& a, const Work& b, double theta, double min_mm) {
  if (a.t.inner_edges_R.empty() && b.t.inner_edges_R.empty()) return false;
  if (a.t.inner_edges_R.empty() != b.t.inner_edges_R.empty()) return true;
  const int n = a.t.silhouette_order;
  if (n == 0) return false;  // any rotation fits the silhouette: inner edges cannot be aligned
  for (int k = 0; k < n; ++k) {
    const double angle = theta + 2 * kPi * k / n;
    const double ab = InnerChamferMm(a, b, angle);
    const double ba = InnerChamferMm(b, a, -angle);
    if (0.5 * (ab + ba) < min_mm) return false;
  }
  return true;
}

}  // namespace

double MeanHeightMm(const PoseTemplate& t) {
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < t.height_cmm.size() && k < t.mask.size(); ++k) {
    if (!t.mask[k]) continue;
    sum += t.height_cmm[k];
    ++count;
  }
  return count > 0 ? 0.01 * sum / static_cast<double>(count) : 0.0;
}

const PoseTemplate* ModelIndex::Pose(int pose_index) const {
  for (const PoseTemplate& t : poses) {
    if (t.pose_index == pose_index) return &t;
  }
  return nullptr;
}

std::vector<int> ModelIndex::TwinsOf(int pose_index, double resolution_mm) const {
  std::vector<int> twins;
  for (const PosePair& p : pairs) {
    if (p.difference_mm >= resolution_mm) continue;
    if (p.a == pose_index) twins.push_back(p.b);
    if (p.b == pose_index) twins.push_back(p.a);
  }
  std::sort(twins.begin(), twins.end());
  twins.erase(std::unique(twins.begin(), twins.end()), twins.end());
  return twins;
}

core::Result<ModelIndex> BuildModelIndex(std::string model_id, std::string source_sha256,
                                         const std::vector<PoseRenders>& renders,
                                         const IndexOptions& options) {
  ModelIndex index;
  index.lattices = std::make_shared<ColumnLatticeStore>();
  index.model_id = std::move(model_id);
  index.source_sha256 = std::move(source_sha256);
  std::vector<Work> work;
  try {
    for (const PoseRenders& r : renders) {
      POSEDB_ASSIGN_OR_RETURN(Work w, BuildPose(r, options));
      work.push_back(std::move(w));
    }
    // Pairs of similar area: aligned by moments, compared by drawing.
    for (size_t i = 0; i < work.size(); ++i) {
      for (size_t j = i + 1; j < work.size(); ++j) {
        const Work& a = work[i];
        const Work& b = work[j];
        const double ratio = a.t.area_mm2 / b.t.area_mm2;
        if (ratio < 0.85 || ratio > 1 / 0.85) continue;
        const double s = a.t.px_per_mm;
        double theta = 0;
        PosePair pair;
        pair.a = a.t.pose_index;
        pair.b = b.t.pose_index;
        const double direct_px = BestDifferencePx(a, b, false, &theta);
        const double mirror_px = BestDifferencePx(a, b, true, nullptr);
        pair.difference_mm = direct_px < kEqualWidthPx ? 0 : direct_px / s;
        pair.mirror_difference_mm = mirror_px < kEqualWidthPx ? 0 : mirror_px / s;
        if (pair.difference_mm == 0) {
          pair.inner_distinguishable = InnerDistinguishable(a, b, theta, options.inner_edge_min_mm);
        }
        if (pair.difference_mm < kPairKeepMm || pair.mirror_difference_mm < kPairKeepMm) {
          index.pairs.push_back(pair);
        }
      }
    }
  } catch (const cv::Exception& e) {
    return core::InternalError("opencv", std::string("building the pose index: ") + e.what());
  }
  for (Work& w : work) index.poses.push_back(std::move(w.t));
  return index;
}

}  // namespace posedb::vision
