#include "vision/matcher.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/parallel.h"
#include "core/stopwatch.h"
#include "vision/projection.h"
#include "vision/segment.h"

namespace posedb::vision {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kInvariantOrder = 8;  // rotation invariants compared up to this order
constexpr int kCandidates = 8;      // poses kept after the invariants
constexpr int kScored = 4;          // (pose, angle) hypotheses scored by placement
// Through the camera, poses whose walls sweep farther than this times the square root of their
// top view's area are scanned over their angles (Scorer::WallsDominate): at 0.3 a 30 mm tall
// box 120 mm off the nadir qualifies, a 6 mm plate anywhere in the field does not.
constexpr double kWallsDominateSweep = 0.3;
// A refinement that lowers a placement's IoU by more than this went astray (MatchFrame).
constexpr double kOvershootIou = 0.05;
// A blob that splits into plausible pieces (BlobReason::kTouching) is matched whole only when
// its silhouette fits this well, or its misfit is no more than kWholeTouchingMisfitPx along
// the model's outline; otherwise it is reported touching. The second lets through a part
// with much outline for its area (a cover's grille of thin bars fits at IoU 0.85 to 0.89,
// 1.2 to 1.7 px per outline px), which a neighbour's whole area would not (two touching
// parts measured 6.5 to 58 px per outline px).
constexpr double kWholeTouchingScore = 0.9;
constexpr double kWholeTouchingMisfitPx = 2.5;
// Any blob, split or not, is one part only when the best fit leaves no part-sized area of the
// frame's coverage unexplained, and predicts no more table than kOnePartDeficitPx per outline
// px; otherwise a confident answer would be a guess. Two touching parts without a neck between
// them fitted the bigger look-alike at IoU 0.6 to 0.9, and left 2.7 to 14 px of coverage
// unexplained per outline px (the excess), or predicted 12 px of table per outline px where
// one look-alike spanned both. A right part alone leaves 0.27 px of excess and 0.5 px of
// deficit at the median, at most 0.6 and 4.6 px (a cover's grille), over 179 parts of
// bench/match_scene_benchmark at both tilts. Above kOnePartExcessPx the excess is looked at:
// a part-sized piece of it (LeftoverOf, at least half the smallest candidate's area) is a
// neighbour, a band or strips are a fit a little off.
constexpr double kOnePartExcessPx = 1.5;
// A part-sized leftover of a fit at least this close that no model explains is the fit's own
// error (the columns' along a 37 mm tall part's walls: IoU 0.97 with a 12 mm^2 piece left),
// and the fit is the answer; touching look-alikes fitted at IoU 0.6 to 0.9.
constexpr double kLeftoverIsErrorScore = 0.95;
constexpr double kOnePartDeficitPx = 7.5;
constexpr int kRefinements = 3;  // projected placements per hypothesis (position, angle)

// One measured part in table coordinates.
struct TablePart {
  const Coverage* coverage = nullptr;
  double area_mm2 = 0;
  Eigen::Vector2d centroid_T = Eigen::Vector2d::Zero();
  ComplexMoments c{};  // table mm, about the centroid
  int max_order = 0;
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();  // region px -> table mm: A p + b
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double mm_per_px = 1;
};

struct Hypothesis {
  const ModelIndex* model = nullptr;
  const PoseTemplate* pose = nullptr;
  double invariant_distance = 0;
  double theta = 0;     // rad
  double residual = 0;  // moments residual at theta
  double scale = 1;
  Eigen::Vector2d origin_T = Eigen::Vector2d::Zero();
  double difference_px2 = std::numeric_limits<double>::infinity();  // soft XOR
  // The part of it that is coverage the placed silhouette leaves unexplained (the frame shows
  // more than the model): a thin band along the outline for the right part, a whole area
  // where a second part touches it.
  double excess_px2 = std::numeric_limits<double>::infinity();
  double iou = 0;
  bool projected = false;  // origin_T and theta refined through the camera (Scorer)
  // Projected: the silhouette's centroid from straight above (the footprint's), about which
  // its symmetric rotations turn it.
  Eigen::Vector2d footprint_T = Eigen::Vector2d::Zero();
  // Projected: the angle and orientation-phase error of the last refinement (secant steps).
  double previous_theta = 0;
  double previous_error = std::numeric_limits<double>::quiet_NaN();
  // The silhouette's orientation barely follows the angle (a tall part's walls dominate it):
  // the angle is then searched on the score itself (Scorer::SearchAngle).
  bool weak_angle = false;
};

bool ByMisfit(const Hypothesis& a, const Hypothesis& b) {
  return a.difference_px2 < b.difference_px2;
}

double NormalizedPower(double area, int k) { return std::pow(area, 0.5 * (k + 2)); }

// Moments of the region (pixel units, y up) in table millimetres through the local linear
// map A (which flips y: table y is image up).
void ToTable(const Silhouette& s, const Eigen::Matrix2d& A, TablePart* part) {
  Eigen::Matrix2d Ap = A;
  Ap.col(1) = -A.col(1);  // acts on (x', y') = (du, -dv)
  const double det = Ap.determinant();
  const bool mirrored = det < 0;
  double phi = 0;
  if (!mirrored) {
    phi = std::atan2(Ap(1, 0) - Ap(0, 1), Ap(0, 0) + Ap(1, 1));
  } else {
    phi = std::atan2(Ap(1, 0) + Ap(0, 1), Ap(0, 0) - Ap(1, 1));
  }
  const double lambda = std::sqrt(std::abs(det));
  part->area_mm2 = s.area * std::abs(det);
  part->max_order = s.max_order;
  std::complex<double> factor = std::abs(det);
  const std::complex<double> step = std::polar(lambda, phi);
  for (int k = 0; k <= s.max_order; ++k) {
    part->c[k] = factor * (mirrored ? std::conj(s.c[k]) : s.c[k]);
    factor *= step;
  }
  part->mm_per_px = lambda;
}

// Template crop pixel (continuous) for region pixel p under hypothesis h: a 2x3 affine.
Eigen::Matrix<double, 2, 3> RegionToTemplate(const TablePart& part, const Hypothesis& h) {
  const PoseTemplate& t = *h.pose;
  const double c = std::cos(h.theta);
  const double s = std::sin(h.theta);
  Eigen::Matrix2d Rt;
  Rt << c, s, -s, c;  // R(-theta)
  // rest = Rt (A p + b - o) / scale; crop = (u0 + S x, v0 - S y)
  const Eigen::Matrix2d flip = (Eigen::Matrix2d() << t.px_per_mm, 0, 0, -t.px_per_mm).finished();
  const Eigen::Matrix2d L = flip * Rt * part.A / h.scale;
  const Eigen::Vector2d k = flip * Rt * (part.b - h.origin_T) / h.scale + t.origin_px;
  Eigen::Matrix<double, 2, 3> M;
  M << L, k;
  return M;
}

// Soft XOR and IoU of the region's coverage and the template placed by h, sampled every
// `stride` pixels.
void ScorePlacement(const TablePart& part, Hypothesis* h, int stride) {
  const Coverage& cov = *part.coverage;
  const PoseTemplate& t = *h->pose;
  const Eigen::Matrix<double, 2, 3> M = RegionToTemplate(part, *h);
  double diff = 0;
  double uni = 0;
  double inside = 0;
  double excess = 0;
  for (int j = 0; j < cov.height; j += stride) {
    const double y = j + 0.5;
    double u = M(0, 1) * y + M(0, 2) + M(0, 0) * 0.5;
    double v = M(1, 1) * y + M(1, 2) + M(1, 0) * 0.5;
    const double du = M(0, 0) * stride;
    const double dv = M(1, 0) * stride;
    const float* row = &cov.c[static_cast<size_t>(j) * cov.width];
    for (int i = 0; i < cov.width; i += stride, u += du, v += dv) {
      const double c = std::clamp(static_cast<double>(row[i]), 0.0, 1.0);
      const double m = t.MaskAt(u, v) ? 1.0 : 0.0;
      diff += std::abs(c - m);
      excess += std::max(0.0, c - m);
      uni += std::max(c, m);
      inside += m;
    }
  }
  const double cell = static_cast<double>(stride) * stride;
  const double px_area = std::abs(part.A.determinant());
  const double expected = t.area_mm2 * h->scale * h->scale / px_area;
  const double spill = std::max(0.0, expected - inside * cell);
  h->difference_px2 = diff * cell + spill;
  h->excess_px2 = excess * cell;
  const double union_px2 = uni * cell + spill;
  h->iou = union_px2 > 0 ? std::clamp(1.0 - h->difference_px2 / union_px2, 0.0, 1.0) : 0.0;
}

// `area_scale`: the template's area as the camera sees it over its area from straight above.
double InvariantDistance(const TablePart& part, const PoseTemplate& t, double area_scale) {
  const int K = std::min(kInvariantOrder, part.max_order);
  double d = 0;
  for (int k = 2; k <= K; ++k) {
    const double vf = std::abs(part.c[k]) / NormalizedPower(part.area_mm2, k);
    const double vt = std::abs(t.moments[k]) / NormalizedPower(t.area_mm2, k);
    const double e = vf - vt;
    d += e * e / (0.003 * 0.003 + 0.0025 * (vf * vf + vt * vt));
  }
  const double log_area = std::log(part.area_mm2 / (t.area_mm2 * area_scale));
  return d + log_area * log_area / 0.01;
}

double MomentResidual(const TablePart& part, const PoseTemplate& t, double theta) {
  const int K = std::min(kMaxMomentOrder, part.max_order);
  double r = 0;
  for (int k = 2; k <= K; ++k) {
    const std::complex<double> uf = part.c[k] / NormalizedPower(part.area_mm2, k);
    const std::complex<double> ut =
        std::polar(1.0, k * theta) * t.moments[k] / NormalizedPower(t.area_mm2, k);
    const double e = std::norm(uf - ut);
    r += e / (0.003 * 0.003 + 0.0025 * std::norm(ut));
  }
  return r;
}

// Angle refinement: a weighted mean of the phase differences of every order the template's
// symmetry allows.
double RefinedAngle(const TablePart& part, const PoseTemplate& t, double theta0) {
  const int n = std::max(1, t.silhouette_order);
  const int K = std::min(kMaxMomentOrder, part.max_order);
  double weights = 0;
  double sum = 0;
  double strongest = 0;
  std::array<double, kMaxMomentOrder + 1> w{};
  for (int k = std::max(2, n); k <= K; k += n) {
    if (k % n != 0 || t.edge_power[k] <= 0) continue;
    w[k] = k * k * std::norm(t.moments[k]) / t.edge_power[k];
    strongest = std::max(strongest, w[k]);
  }
  for (int k = std::max(2, n); k <= K; k += n) {
    if (w[k] < 1e-3 * strongest || w[k] <= 0) continue;
    const double phase = WrapPi(std::arg(part.c[k]) - std::arg(t.moments[k]) - k * theta0);
    if (std::abs(phase) > kPi / 2) continue;  // this order is not consistent with theta0
    sum += w[k] * phase / k;
    weights += w[k];
  }
  return weights > 0 ? theta0 + sum / weights : theta0;
}

// Angle hypotheses for template t, best residual first (at most `keep`).
std::vector<std::pair<double, double>> AngleHypotheses(const TablePart& part, const PoseTemplate& t,
                                                       int keep) {
  std::vector<std::pair<double, double>> out;  // (residual, theta)
  if (t.silhouette_order == 0 || t.orientation_order <= 0) {
    out.emplace_back(MomentResidual(part, t, 0.0), 0.0);
    return out;
  }
  const int k = t.orientation_order;
  const int n = std::max(1, t.silhouette_order);
  const double base = (std::arg(part.c[k]) - std::arg(t.moments[k])) / k;
  for (int j = 0; j < k / n; ++j) {
    const double theta = WrapPi(base + 2 * kPi * j / k);
    out.emplace_back(MomentResidual(part, t, theta), theta);
  }
  std::sort(out.begin(), out.end());
  if (static_cast<int>(out.size()) > keep) out.resize(static_cast<size_t>(keep));
  for (auto& [residual, theta] : out) {
    theta = RefinedAngle(part, t, theta);
    residual = MomentResidual(part, t, theta);
  }
  return out;
}

// Each pose at its best two moment angles (AngleHypotheses), in the poses' order.
std::vector<Hypothesis> AtMomentAngles(const TablePart& part,
                                       const std::vector<Hypothesis>& poses) {
  std::vector<Hypothesis> out;
  for (const Hypothesis& pose : poses) {
    for (const auto& [residual, theta] : AngleHypotheses(part, *pose.pose, 2)) {
      Hypothesis h = pose;
      h.theta = theta;
      h.residual = residual;
      out.push_back(h);
    }
  }
  return out;
}

void Place(const TablePart& part, Hypothesis* h) {
  const PoseTemplate& t = *h->pose;
  h->scale = std::sqrt(part.area_mm2 / t.area_mm2);
  const Eigen::Rotation2Dd R(h->theta);
  h->origin_T = part.centroid_T - h->scale * (R * t.centroid_R);
}

double ReducedAngle(double theta, int order) {
  if (order == 0) return 0;
  const double period = 2 * kPi / order;
  double r = theta - period * std::round(theta / period);
  if (r <= -period / 2 + 1e-12) r += period;
  return r;
}

Eigen::Matrix4d WorldOf(const CameraModel& camera, const Eigen::Vector2d& p_T, double theta,
                        const PoseTemplate& t) {
  Eigen::Isometry3d X_TR = Eigen::Isometry3d::Identity();
  X_TR.translate(Eigen::Vector3d(p_T.x(), p_T.y(), 0));
  X_TR.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  return (camera.calibration().X_WT * X_TR * t.X_RM).matrix();
}

// Places and scores hypotheses for one part. With the camera's centre known, through the
// real projection (vision/projection.h): the scale is the camera's, not free; the position
// and angle are refined until the predicted silhouette's centroid and orientation moment
// match the frame's; the score compares the prediction with the frame's coverage. Without a
// centre (an orthographic view), the template is scaled to the blob and placed by moments.
class Scorer {
 public:
  // factor > 1: at 1/factor resolution, the coverage averaged over factor x factor blocks (a
  // coarse pass that ranks every candidate cheaply).
  Scorer(const TablePart& part, const std::optional<Eigen::Vector3d>& centre_T, int factor = 1)
      : part_(part), full_det_(part.A.determinant()), centre_T_(centre_T) {
    if (factor > 1) Coarsen(factor);
    region_.A = part_.A;
    region_.b = part_.b;
    region_.width = part_.coverage->width;
    region_.height = part_.coverage->height;
  }
  Scorer(const Scorer&) = delete;
  Scorer& operator=(const Scorer&) = delete;

  bool projects() const { return centre_T_.has_value(); }

  // The range of areas (mm^2) the camera can see t's silhouette with here: from its top
  // surface magnified to, at most, its top magnified and swept by the parallax of its full
  // height (the side walls).
  std::pair<double, double> AreaRange(const PoseTemplate& t) const {
    if (!projects()) return {t.area_mm2, t.area_mm2};
    const double f = Magnification(t.mean_height_mm);
    const double side = std::sqrt(t.area_mm2) * Magnification(t.top_height_mm) + WallSweep(t);
    return {t.area_mm2 * f * f, side * side};
  }

  // Places h (from its pose and theta) and scores it; `stride` applies to the orthographic
  // score only.
  void Evaluate(Hypothesis* h, int stride) {
    if (!projects()) {
      Place(part_, h);
      ScorePlacement(part_, h, stride);
      return;
    }
    InitialPlacement(h);
    Polish(h);
  }

  // Projected: places h by its centroid, where its walls show moves and turns it once so that
  // its predicted silhouette's centroid and orientation meet the frame's, and scores it: a
  // quick look. Unmoved, a tall part's walls put its prediction cells away from the frame's
  // (half their sweep) and it would rank below a flatter look-alike; a flat one's top view
  // is placed by its moments already.
  void Glance(Hypothesis* h) {
    InitialPlacement(h);
    h->previous_error = std::numeric_limits<double>::quiet_NaN();  // a fresh look: no secant
    if (ShowsWalls(*h->pose)) Refine(h);
    ScoreProjected(h);
  }

  // Whether the camera sees t's side walls here enough that its silhouette's orientation
  // differs from its top view's (the parallax of its top over its size): then its angle
  // cannot be taken from the top view's moments alone.
  bool ShowsWalls(const PoseTemplate& t) const {
    if (!projects()) return false;
    return WallSweep(t) > 0.05 * std::sqrt(t.area_mm2);
  }

  // Whether t's walls sweep so far here that its silhouette's moments do not give its angle:
  // a 30 mm tall box standing on its end in a frame's corner glanced 30 degrees off at its
  // moment angles and ranked 31st; a 50 mm tall L bracket on its end was not among the best
  // nine. Such poses are scanned over their angles whatever their glance (CoarseCandidates).
  bool WallsDominate(const PoseTemplate& t) const {
    return projects() && WallSweep(t) > kWallsDominateSweep * std::sqrt(t.area_mm2);
  }

  // Whether SearchAngle would search h's angle.
  bool SearchesAngle(const Hypothesis& h) const {
    return h.weak_angle && h.pose->silhouette_order != 0 && ShowsWalls(*h.pose);
  }

  // Projected: where h's angle is weakly tied to its silhouette's orientation, turns it about
  // the measured centroid by first_step_deg while the score improves, then by half that, and
  // so on down to last_step_deg (at most max_trials trials). h's score must be this scorer's.
  void SearchAngle(Hypothesis* h, double first_step_deg = 8, double last_step_deg = 1,
                   int max_trials = 16) {
    if (!SearchesAngle(*h)) return;
    double step_deg = first_step_deg;
    for (int trials = 0; step_deg >= last_step_deg && trials < max_trials;) {
      bool better = false;
      for (const double sign : {1.0, -1.0}) {
        Hypothesis trial = *h;
        const Eigen::Rotation2Dd R(sign * step_deg * kPi / 180);
        trial.origin_T = part_.centroid_T + R * (h->origin_T - part_.centroid_T);
        trial.theta += sign * step_deg * kPi / 180;
        Refine(&trial, /*turn_too=*/false);  // the position follows the turn
        ScoreProjected(&trial);
        ++trials;
        if (trial.difference_px2 < h->difference_px2) {
          *h = trial;
          better = true;
          break;
        }
      }
      if (!better) step_deg /= 2;  // climb at this step while the score improves
    }
    h->footprint_T = h->origin_T + Eigen::Rotation2Dd(h->theta) * h->pose->centroid_R;
  }

  // Projected: refines h from its current placement, then scores it.
  // `refinements`: 1 where a coarser pass has refined it already.
  void Polish(Hypothesis* h, int refinements = kRefinements) {
    for (int k = 0; k < refinements; ++k) Refine(h);
    ScoreProjected(h);
    h->footprint_T = h->origin_T + Eigen::Rotation2Dd(h->theta) * h->pose->centroid_R;
  }

 private:
  void Coarsen(int factor) {
    const Coverage& fine = *part_.coverage;
    const cv::Mat c(fine.height, fine.width, CV_32F, const_cast<float*>(fine.c.data()));
    cv::Mat clamped;
    cv::min(cv::max(c, 0.0), 1.0, clamped);
    cv::Mat small;
    cv::resize(clamped, small,
               cv::Size((fine.width + factor - 1) / factor, (fine.height + factor - 1) / factor), 0,
               0, cv::INTER_AREA);
    coarse_.width = small.cols;
    coarse_.height = small.rows;
    coarse_.c.assign(small.begin<float>(), small.end<float>());
    part_.coverage = &coarse_;
    // Region pixel p of the coarse grid is fine pixel p * (fine size / coarse size).
    part_.A.col(0) *= static_cast<double>(fine.width) / coarse_.width;
    part_.A.col(1) *= static_cast<double>(fine.height) / coarse_.height;
  }

  double Magnification(double z_mm) const {
    const double cz = centre_T_->z();
    return cz > z_mm + 1 ? cz / (cz - z_mm) : 1.0;
  }

  // How far (mm) the camera sees t's top displaced from its foot, here: the parallax sweep of
  // its walls.
  double WallSweep(const PoseTemplate& t) const {
    return (part_.centroid_T - centre_T_->head<2>()).norm() * (Magnification(t.top_height_mm) - 1);
  }

  // The footprint's centroid where the measured one lies once the parallax of the part's mean
  // height is taken out.
  void InitialPlacement(Hypothesis* h) const {
    const PoseTemplate& t = *h->pose;
    const Eigen::Vector2d nadir = centre_T_->head<2>();
    const Eigen::Vector2d footprint =
        nadir + (part_.centroid_T - nadir) / Magnification(t.mean_height_mm);
    h->scale = 1;
    h->origin_T = footprint - Eigen::Rotation2Dd(h->theta) * t.centroid_R;
    h->projected = true;
  }

  // One Gauss-Newton-like step: moves the placement by the difference of the centroids (over
  // the mean magnification) and turns it by the phase difference of the orientation moment.
  void Refine(Hypothesis* h, bool turn_too = true) {
    const PoseTemplate& t = *h->pose;
    ProjectSilhouette(t, {h->origin_T, h->theta}, &*centre_T_, region_, &projection_,
                      LatticesOf(*h));
    const int order = std::min(t.orientation_order, part_.max_order);
    const auto [x0, y0, x1, y1] = projection_.bounds;
    const Silhouette predicted =
        MomentsOfMask(projection_.mask.data() + static_cast<size_t>(y0) * region_.width + x0,
                      x1 - x0, y1 - y0, region_.width, Eigen::Vector2d(x0, y0), order);
    if (predicted.area <= 0) return;
    TablePart mapped;
    ToTable(predicted, part_.A, &mapped);
    const Eigen::Vector2d centroid_T = part_.A * predicted.centroid + part_.b;
    h->origin_T += (part_.centroid_T - centroid_T) / Magnification(t.mean_height_mm);
    if (turn_too && t.silhouette_order != 0 && order >= 1 && std::abs(mapped.c[order]) > 0 &&
        std::abs(part_.c[order]) > 0) {
      // The phase error, and a secant step on it once there is a previous one: where the
      // walls dominate the silhouette its orientation follows the part's angle only partly,
      // and the plain step (the error itself) would creep.
      const double error = std::arg(part_.c[order] * std::conj(mapped.c[order])) / order;
      double turn = error;
      // A slope from steps too small to measure it (a converged angle) would be noise.
      if (std::isfinite(h->previous_error) &&
          std::abs(h->previous_theta - h->theta) > 0.2 * kPi / 180) {
        const double slope = (h->previous_error - error) / (h->previous_theta - h->theta);
        if (slope > 0.1 && slope < 1.5) turn = error / slope;
        h->weak_angle = !(slope > 0.5);
      }
      turn = std::clamp(turn, -kPi / (2 * order), kPi / (2 * order));
      h->previous_error = error;
      h->previous_theta = h->theta;
      // Turn about the measured centroid, where the predicted one now lies.
      const Eigen::Vector2d pivot = part_.centroid_T;
      const Eigen::Rotation2Dd R(turn);
      h->origin_T = pivot + R * (h->origin_T - pivot);
      h->theta += turn;
    }
  }

  // A model's lattices last as long as its index: its poses are projected frame after frame.
  ColumnLatticeStore* LatticesOf(const Hypothesis& h) {
    return h.model != nullptr && h.model->lattices ? h.model->lattices.get() : &own_lattices_;
  }

  void ScoreProjected(Hypothesis* h) {
    const PoseTemplate& t = *h->pose;
    ProjectSilhouette(t, {h->origin_T, h->theta}, &*centre_T_, region_, &projection_,
                      LatticesOf(*h));
    // With m in {0, 1}: |c - m| = c + m - 2 c m and max(c, m) = c + m - c m, so the sums need
    // only the coverage under the prediction and the prediction's area.
    if (clamped_.empty()) ClampCoverage();
    float under = 0;
    int area = 0;
    const auto [x0, y0, x1, y1] = projection_.bounds;  // the prediction lies within
    for (int y = y0; y < y1; ++y) {
      const size_t row = static_cast<size_t>(y) * region_.width;
      const std::uint8_t* mask = projection_.mask.data() + row;
      const float* coverage = clamped_.data() + row;
      for (int x = x0; x < x1; ++x) {
        under += mask[x] ? coverage[x] : 0.0f;
        area += mask[x];
      }
    }
    const double inside = area;
    const double diff = coverage_sum_ + inside - 2.0 * under;
    const double uni = coverage_sum_ + inside - under;
    // In the part's own pixels whatever this scorer's resolution, so passes compare.
    const double cell_px2 = std::abs(part_.A.determinant() / full_det_);
    h->difference_px2 = (diff + projection_.outside_px) * cell_px2;
    h->excess_px2 = (coverage_sum_ - under) * cell_px2;
    const double union_px2 = (uni + projection_.outside_px) * cell_px2;
    h->iou = union_px2 > 0 ? std::clamp(1.0 - h->difference_px2 / union_px2, 0.0, 1.0) : 0.0;
    const double predicted = (inside + projection_.outside_px) * cell_px2;
    const double measured = part_.area_mm2 / std::abs(full_det_);
    h->scale = predicted > 0 ? std::sqrt(measured / predicted) : 1.0;
  }

  // The coverage clipped to [0, 1], and its sum: what the projected scores compare with.
  void ClampCoverage() {
    const Coverage& cov = *part_.coverage;
    clamped_.resize(cov.c.size());
    double sum = 0;
    for (size_t i = 0; i < cov.c.size(); ++i) {
      clamped_[i] = std::clamp(cov.c[i], 0.0f, 1.0f);
      sum += clamped_[i];
    }
    coverage_sum_ = sum;
  }

  TablePart part_;
  double full_det_;  // of the part's own region pixels (mm^2 each)
  std::vector<float> clamped_;
  double coverage_sum_ = 0;
  Coverage coarse_;
  std::optional<Eigen::Vector3d> centre_T_;
  RegionGeometry region_;
  ProjectedSilhouette projection_;
  ColumnLatticeStore own_lattices_;  // for templates outside a model index
};

// Resolutions of the passes through the camera: the part about `cells` cells across.
int FactorFor(const Coverage& coverage, double cells) {
  const double across = std::sqrt(std::max(1.0, coverage.moments.area));
  return std::clamp(static_cast<int>(across / cells), 1, 16);
}
constexpr double kGlanceCells = 16;  // every pose and angle, placed by its centroid
constexpr double kCoarseCells = 40;  // the best kPolished of those, refined
constexpr double kFineCells = 60;    // the best kScoredProjected of those, refined and scored
constexpr int kScoredProjected = 2;
constexpr size_t kPolished = 3;
// Up to kPolishedClose more are refined where their glance misfit is within kGlanceClose times
// the best's: one centroid step on the glance's grid leaves a tall part's walls off by up to
// half their sweep, and the glance misranks poses that close (a 37 mm tall printer part's
// true pose came fourth at 1.5 times the best's misfit, and won once refined).
constexpr size_t kPolishedClose = 2;
constexpr double kGlanceClose = 1.6;
// The fine grid's angle search (MatchFrame): 16 trials cost 40 % of a frame's time at p50,
// 6 about 15 %, and still bring a 58 mm tall part's 2.1 degrees down to 0.05.
constexpr int kFineAngleTrials = 6;

// The finest difference between two poses' silhouettes that the camera resolves here: poses
// closer than that are twins (ModelIndex::TwinsOf).
double TwinResolutionMm(const TablePart& part) { return 1.5 * part.mm_per_px; }

bool SamePoseOrTwin(const Hypothesis& a, const Hypothesis& b, double resolution_mm) {
  if (a.model != b.model) return false;
  if (a.pose == b.pose) return true;
  const std::vector<int> twins = a.model->TwinsOf(a.pose->pose_index, resolution_mm);
  return std::binary_search(twins.begin(), twins.end(), b.pose->pose_index);
}

// The best `count` of `sorted` (best first) that each add something: not the same pose as a
// better one at about its angle (within 10 degrees, over the pose's symmetry), nor a twin of a
// better pose (twins look alike and tie: the best's twins are each tried after it, in
// MatchFrame). Without this a nut's six sides, or a box's two ends, fill every slot and crowd
// out the other models.
std::vector<Hypothesis> Distinct(std::vector<Hypothesis> sorted, size_t count,
                                 double resolution_mm) {
  constexpr double kSameAngle = 10 * kPi / 180;
  std::vector<Hypothesis> kept;
  for (Hypothesis& h : sorted) {
    if (kept.size() >= count) break;
    const bool redundant = std::any_of(kept.begin(), kept.end(), [&](const Hypothesis& k) {
      if (!SamePoseOrTwin(k, h, resolution_mm)) return false;
      if (k.pose != h.pose || h.pose->symmetry_order == 0) return true;
      const double period = 2 * kPi / h.pose->symmetry_order;
      return std::abs(std::remainder(h.theta - k.theta, period)) < kSameAngle;
    });
    if (!redundant) kept.push_back(std::move(h));
  }
  return kept;
}

// Through the camera: every candidate pose glanced at on a coarse grid at its moment angles;
// the best kScanPoses of them that show their walls also at angles 22.5 degrees apart over
// their symmetry period (their top view's moments do not give their angle); the best
// kPolished of all those refined on a finer grid. Best first. `at_angles`: the candidate poses
// at their moment angles (AtMomentAngles).
std::vector<Hypothesis> CoarseCandidates(const TablePart& part,
                                         const std::optional<Eigen::Vector3d>& centre_T,
                                         std::vector<Hypothesis> at_angles,
                                         const Coverage& coverage, size_t kScanPoses = 4,
                                         size_t polished = kPolished) {
  constexpr int kScanAnglesPerTurn = 16;
  // Besides the glance's best, the best poses by their invariants are scanned: a tall part's
  // walls turn its silhouette away from its top view's moment angles, and unscanned its true
  // pose can glance worse than look-alikes (a 21 mm tall corner bracket at the frame's edge,
  // first by its invariants, was not among the glance's best dozen).
  constexpr size_t kScanByInvariants = 2;
  // And the best few whose walls dominate their silhouette (Scorer::WallsDominate), each scan
  // being 4 to 16 glances: all of them cost 31 % of a tilted frame's instructions, these 7 %.
  constexpr size_t kScanDominated = 4;
  Scorer glance(part, centre_T, FactorFor(coverage, kGlanceCells));
  std::vector<Hypothesis> out = std::move(at_angles);
  for (Hypothesis& h : out) glance.Glance(&h);
  std::vector<Hypothesis> by_invariants = kScanPoses > 0 ? out : std::vector<Hypothesis>();
  std::sort(out.begin(), out.end(), ByMisfit);
  const double resolution_mm = TwinResolutionMm(part);
  std::vector<Hypothesis> scanned;
  // Adds h's pose at angles over its symmetry period unless it or a twin is scanned already
  // (h by value: it may be an element of `out`, which grows).
  const auto scan = [&](Hypothesis h) {
    if (std::any_of(scanned.begin(), scanned.end(),
                    [&](const Hypothesis& s) { return SamePoseOrTwin(s, h, resolution_mm); })) {
      return;
    }
    scanned.push_back(h);
    // The walls break the top view's symmetry down to the part's own (a standing L bracket's
    // rectangle from above is two placements): scan over the part's period.
    const PoseTemplate& t = *h.pose;
    if (!glance.ShowsWalls(t) || t.symmetry_order == 0) return;
    const double period = 2 * kPi / std::max(1, t.symmetry_order);
    const int angles = std::max(4, kScanAnglesPerTurn / std::max(1, t.symmetry_order));
    for (int j = 1; j < angles; ++j) {
      Hypothesis turned = h;
      turned.theta += period * j / angles;
      glance.Glance(&turned);
      out.push_back(turned);
    }
  };
  for (size_t k = 0, n = out.size(); k < n && scanned.size() < kScanPoses; ++k) scan(out[k]);
  if (kScanPoses > 0) {
    const size_t before = scanned.size();
    for (size_t k = 0, n = out.size(); k < n && scanned.size() < before + kScanDominated; ++k) {
      if (glance.WallsDominate(*out[k].pose)) scan(out[k]);
    }
  }
  const size_t by_glance = scanned.size();
  for (size_t k = 0; k < by_invariants.size() && scanned.size() < by_glance + kScanByInvariants;
       ++k) {
    scan(by_invariants[k]);
  }
  std::sort(out.begin(), out.end(), ByMisfit);
  out = Distinct(std::move(out), polished + kPolishedClose, resolution_mm);
  for (size_t k = polished; k < out.size(); ++k) {
    if (out[k].difference_px2 > kGlanceClose * out.front().difference_px2) {
      out.resize(k);
      break;
    }
  }
  Scorer coarse(part, centre_T, FactorFor(coverage, kCoarseCells));
  for (Hypothesis& h : out) coarse.Polish(&h, 2);
  std::sort(out.begin(), out.end(), ByMisfit);
  // The best only: a search of its angle on the score costs up to 16 projections per
  // resolution. Its large turns are told apart on the glance's grid already, at a sixth of the
  // cost; the small ones need the finer grid.
  if (!out.empty() && coarse.SearchesAngle(out.front())) {
    Hypothesis& best = out.front();
    glance.Polish(&best, 0);
    glance.SearchAngle(&best, 8, 4);
    coarse.Polish(&best, 0);
    coarse.SearchAngle(&best, 2, 1);
  }
  return out;
}

// Through the camera the walls show which of a silhouette's symmetric placements the part lies
// in: each such option is turned into place, refined and scored, and kept when within
// `tie_px2` of the best; every option is ordered best first. Other poses tied with the best
// (twins, look-alikes) stay alternatives: the columns' model error is of the order of their
// differences. `OptionT` has h and extra.
template <typename OptionT>
void KeepTiedProjections(Scorer& scorer, double tie_px2, std::vector<OptionT>& options) {
  std::vector<const PoseTemplate*> turned;  // poses with placements turned into place
  for (OptionT& o : options) {
    if (o.extra == 0 || !o.h.projected) continue;
    Hypothesis h = o.h;
    h.theta += o.extra;
    h.origin_T = o.h.footprint_T - Eigen::Rotation2Dd(h.theta) * o.h.pose->centroid_R;
    scorer.Polish(&h);
    o.h = h;
    o.extra = 0;
    turned.push_back(o.h.pose);
  }
  std::stable_sort(options.begin(), options.end(), [](const OptionT& a, const OptionT& b) {
    return a.h.difference_px2 < b.h.difference_px2;
  });
  if (turned.empty()) return;
  const double best = options.front().h.difference_px2;
  const auto ruled_out = [&](const OptionT& o) {
    const bool decided = std::find(turned.begin(), turned.end(), o.h.pose) != turned.end();
    return decided && o.h.difference_px2 - best > tie_px2;
  };
  options.erase(std::remove_if(options.begin() + 1, options.end(), ruled_out), options.end());
}

// What matching one blob found: a part or an unmatched blob, and its time.
struct BlobOutcome {
  std::vector<PartMatch> parts;
  std::vector<UnmatchedBlob> unmatched;
  MatchTimings timing;
};

// The region around a blob as canonical floats, in frame pixels or rectified onto a
// table-aligned grid when the camera is not locally a similarity.
struct Region {
  std::vector<float> canonical;
  int width = 0;
  int height = 0;
  double threshold = 0;
  bool rectified = false;
  int x0 = 0;  // frame px of the region's corner (direct regions)
  int y0 = 0;
  Eigen::Vector2d grid_origin_T = Eigen::Vector2d::Zero();  // rectified: table of corner
  double grid_mm = 0;
};

bool LocallySimilar(const CameraModel& camera, const cv::Rect& roi) {
  if (camera.has_distortion()) return false;
  if (camera.calibration().mapping == TableMapping::kScale) return true;
  const Eigen::Vector2d c(roi.x + roi.width / 2.0, roi.y + roi.height / 2.0);
  const Eigen::Matrix2d J = camera.Jacobian(c);
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(J);
  const double s0 = svd.singularValues()(0);
  const double s1 = svd.singularValues()(1);
  if (s0 / s1 - 1 > 1e-3) return false;
  const Eigen::Vector2d t_c = camera.TableOfPixel(c);
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(roi.x, roi.y), Eigen::Vector2d(roi.x + roi.width, roi.y),
        Eigen::Vector2d(roi.x, roi.y + roi.height),
        Eigen::Vector2d(roi.x + roi.width, roi.y + roi.height)}) {
    const Eigen::Vector2d linear = t_c + J * (corner - c);
    if ((camera.TableOfPixel(corner) - linear).norm() / s1 > 0.02) return false;
  }
  return true;
}

Region MakeRegion(GrayView frame, GrayView background, const Segmentation& seg,
                  const CameraModel& camera, const cv::Rect& roi) {
  Region r;
  r.threshold = seg.ThresholdAt(roi.x + roi.width / 2.0, roi.y + roi.height / 2.0);
  std::vector<float> direct(static_cast<size_t>(roi.area()));
  for (int j = 0; j < roi.height; ++j) {
    for (int i = 0; i < roi.width; ++i) {
      direct[static_cast<size_t>(j) * roi.width + i] =
          CanonicalAt(frame, background, seg, roi.x + i, roi.y + j);
    }
  }
  if (LocallySimilar(camera, roi)) {
    r.canonical = std::move(direct);
    r.width = roi.width;
    r.height = roi.height;
    r.x0 = roi.x;
    r.y0 = roi.y;
    return r;
  }
  // Rectify: a grid of square table cells at the local scale, covering the region.
  const Eigen::Vector2d c(roi.x + roi.width / 2.0, roi.y + roi.height / 2.0);
  const double m = std::sqrt(std::abs(camera.Jacobian(c).determinant()));
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(roi.x, roi.y), Eigen::Vector2d(roi.x + roi.width, roi.y),
        Eigen::Vector2d(roi.x, roi.y + roi.height),
        Eigen::Vector2d(roi.x + roi.width, roi.y + roi.height)}) {
    const Eigen::Vector2d t = camera.TableOfPixel(corner);
    lo = lo.cwiseMin(t);
    hi = hi.cwiseMax(t);
  }
  r.rectified = true;
  r.grid_mm = m;
  r.grid_origin_T = {lo.x(), hi.y()};
  r.width = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / m)));
  r.height = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / m)));
  // The camera's mapping is smooth over a region: evaluated every kMapStep cells and
  // interpolated bilinearly between (under 0.01 px from the exact map for |k1| <= 0.3 over the
  // frame; the exact map costs a lens model per cell).
  constexpr int kMapStep = 8;
  const int nodes_x = (r.width + kMapStep - 1) / kMapStep + 1;
  const int nodes_y = (r.height + kMapStep - 1) / kMapStep + 1;
  std::vector<Eigen::Vector2d> nodes(static_cast<size_t>(nodes_x) * nodes_y);
  for (int nj = 0; nj < nodes_y; ++nj) {
    for (int ni = 0; ni < nodes_x; ++ni) {
      const Eigen::Vector2d p_T(lo.x() + (ni * kMapStep + 0.5) * m,
                                hi.y() - (nj * kMapStep + 0.5) * m);
      nodes[static_cast<size_t>(nj) * nodes_x + ni] =
          camera.PixelOfTable(p_T) - Eigen::Vector2d(0.5 + roi.x, 0.5 + roi.y);
    }
  }
  cv::Mat map_x(r.height, r.width, CV_32F);
  cv::Mat map_y(r.height, r.width, CV_32F);
  for (int j = 0; j < r.height; ++j) {
    const int nj = j / kMapStep;
    const double fy = static_cast<double>(j - nj * kMapStep) / kMapStep;
    float* row_x = map_x.ptr<float>(j);
    float* row_y = map_y.ptr<float>(j);
    for (int i = 0; i < r.width; ++i) {
      const int ni = i / kMapStep;
      const double fx = static_cast<double>(i - ni * kMapStep) / kMapStep;
      const Eigen::Vector2d* n0 = &nodes[static_cast<size_t>(nj) * nodes_x + ni];
      const Eigen::Vector2d* n1 = n0 + nodes_x;
      const Eigen::Vector2d q =
          (1 - fy) * ((1 - fx) * n0[0] + fx * n0[1]) + fy * ((1 - fx) * n1[0] + fx * n1[1]);
      row_x[i] = static_cast<float>(q.x());
      row_y[i] = static_cast<float>(q.y());
    }
  }
  const cv::Mat src(roi.height, roi.width, CV_32F, direct.data());
  cv::Mat out;
  cv::remap(src, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(seg.table_level));
  r.canonical.assign(out.begin<float>(), out.end<float>());
  return r;
}

// The segmentation's own measurement of a blob (segment.h BlobRegion) as the matcher's region
// and coverage, with the moments up to max_order (moved out of `measured`).
Region MeasuredRegion(BlobRegion& measured, const Segmentation& seg) {
  Region r;
  r.canonical = std::move(measured.canonical);
  r.width = measured.coverage.width;
  r.height = measured.coverage.height;
  r.x0 = measured.x;
  r.y0 = measured.y;
  r.threshold = seg.ThresholdAt(r.x0 + r.width / 2.0, r.y0 + r.height / 2.0);
  return r;
}

core::Result<Coverage> MeasuredCoverage(BlobRegion& measured, int max_order) {
  Coverage c = std::move(measured.coverage);
  c.moments = MomentsOf(c.c.data(), c.width, c.height, c.width, {0, 0}, max_order);
  if (c.moments.area <= 0) return core::NotFoundError("no_part", "the part has no area");
  return c;
}

// The highest moment order any candidate template needs.
int NeededOrder(const std::vector<const ModelIndex*>& models) {
  int order = kInvariantOrder;
  for (const ModelIndex* m : models) {
    for (const PoseTemplate& t : m->poses) order = std::max(order, t.orientation_order);
  }
  return std::min(order, kMaxMomentOrder);
}

// Inner-edge support of each option: the mean gradient of the frame (over the part's
// contrast) along the option's inner edges (crease lines of the shaded render) placed there.
// When one option is clearly best supported, the options it beats are dropped and it comes
// first; options are reordered but never invented. `OptionT` has h, extra and support.
// Through the camera only options whose projected misfit is within `tie_px2` of the best may
// win: the edges decide what the silhouette cannot, never against what it shows (a screw
// standing on its head, at IoU 0.90, lost to its twin on its tip at 0.69, whose socket's edges
// happened to fall on the frame's).
template <typename OptionT>
void ResolveByInnerEdges(const TablePart& part, const Region& region, const Coverage& cov,
                         std::vector<OptionT>& options, int band_px, double tie_px2) {
  bool any_edges = false;
  for (const OptionT& o : options) any_edges = any_edges || !o.h.pose->inner_edges_R.empty();
  if (!any_edges) return;
  const cv::Mat J(region.height, region.width, CV_32F, const_cast<float*>(region.canonical.data()));
  cv::Mat gx;
  cv::Mat gy;
  cv::Sobel(J, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(J, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::Mat magnitude;
  cv::magnitude(gx, gy, magnitude);
  const cv::Mat inside(cov.height, cov.width, CV_8UC1,
                       const_cast<std::uint8_t*>(cov.inside.data()));
  cv::Mat interior;
  const int r = band_px + 2;
  cv::erode(inside, interior,
            cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  const double baseline = cv::mean(magnitude, interior)[0];
  const Eigen::Matrix2d A_inv = part.A.inverse();
  for (OptionT& o : options) {
    const PoseTemplate& t = *o.h.pose;
    if (t.inner_edges_R.empty()) {
      o.support = baseline / cov.contrast;
      continue;
    }
    Hypothesis moved = o.h;
    moved.theta = o.h.theta + o.extra;
    Place(part, &moved);
    const Eigen::Rotation2Dd R(moved.theta);
    double sum = 0;
    int count = 0;
    for (const Eigen::Vector2f& q : t.inner_edges_R) {
      const Eigen::Vector2d p_T = moved.origin_T + moved.scale * (R * q.cast<double>());
      const Eigen::Vector2d p = A_inv * (p_T - part.b);  // region continuous px
      const int i = static_cast<int>(std::floor(p.x() - 0.5));
      const int j = static_cast<int>(std::floor(p.y() - 0.5));
      if (i < 0 || j < 0 || i + 1 >= cov.width || j + 1 >= cov.height) continue;
      if (!interior.at<std::uint8_t>(j, i)) continue;
      const double fx = p.x() - 0.5 - i;
      const double fy = p.y() - 0.5 - j;
      const double value =
          (1 - fy) * ((1 - fx) * magnitude.at<float>(j, i) + fx * magnitude.at<float>(j, i + 1)) +
          fy * ((1 - fx) * magnitude.at<float>(j + 1, i) + fx * magnitude.at<float>(j + 1, i + 1));
      sum += value;
      ++count;
    }
    o.support = count >= 8 ? sum / count / cov.contrast : baseline / cov.contrast;
  }
  double best_difference = std::numeric_limits<double>::infinity();
  for (const OptionT& o : options) {
    if (o.h.projected) best_difference = std::min(best_difference, o.h.difference_px2);
  }
  const auto may_win = [&](const OptionT& o) {
    return !o.h.projected || o.h.difference_px2 - best_difference <= tie_px2;
  };
  size_t winner = 0;
  for (size_t k = 1; k < options.size(); ++k) {
    if (may_win(options[k]) && options[k].support > options[winner].support) winner = k;
  }
  const double floor = baseline / cov.contrast;
  const double top = options[winner].support;
  // Decisive: the winner's edges stand out from the interior and from every option dropped.
  if (top < 2 * floor + 0.01) return;
  std::vector<OptionT> kept = {options[winner]};
  for (size_t k = 0; k < options.size(); ++k) {
    if (k == winner) continue;
    const double lead = top - options[k].support;
    if (lead < 0.5 * (top - floor)) kept.push_back(options[k]);
  }
  options = std::move(kept);
}

// h's predicted silhouette over part's coverage grid: 1 where the part is seen.
std::vector<std::uint8_t> PredictedMask(const TablePart& part, const Hypothesis& h,
                                        const std::optional<Eigen::Vector3d>& centre_T) {
  const Coverage& cov = *part.coverage;
  if (centre_T) {
    RegionGeometry region;
    region.A = part.A;
    region.b = part.b;
    region.width = cov.width;
    region.height = cov.height;
    ProjectedSilhouette projection;
    ProjectSilhouette(*h.pose, {h.origin_T, h.theta}, &*centre_T, region, &projection,
                      h.model != nullptr ? h.model->lattices.get() : nullptr);
    return std::move(projection.mask);
  }
  std::vector<std::uint8_t> mask(cov.c.size(), 0);
  const Eigen::Matrix<double, 2, 3> M = RegionToTemplate(part, h);
  for (int j = 0; j < cov.height; ++j) {
    for (int i = 0; i < cov.width; ++i) {
      const Eigen::Vector2d t = M * Eigen::Vector3d(i + 0.5, j + 0.5, 1);
      mask[static_cast<size_t>(j) * cov.width + i] = h.pose->MaskAt(t.x(), t.y()) ? 1 : 0;
    }
  }
  return mask;
}

// The frame pixels' bounding box (u, v, width, height) of a coverage's part (above half).
std::array<int, 4> FrameBox(const Coverage& coverage, const Region& region,
                            const CameraModel& camera) {
  int x0 = coverage.width, y0 = coverage.height, x1 = -1, y1 = -1;
  for (int j = 0; j < coverage.height; ++j) {
    for (int i = 0; i < coverage.width; ++i) {
      if (coverage.c[static_cast<size_t>(j) * coverage.width + i] < 0.5f) continue;
      x0 = std::min(x0, i), x1 = std::max(x1, i), y0 = std::min(y0, j), y1 = std::max(y1, j);
    }
  }
  if (x1 < 0) return {0, 0, 0, 0};
  if (!region.rectified) return {region.x0 + x0, region.y0 + y0, x1 - x0 + 1, y1 - y0 + 1};
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const auto& [i, j] : {std::pair{x0, y0}, {x1 + 1, y0}, {x0, y1 + 1}, {x1 + 1, y1 + 1}}) {
    const Eigen::Vector2d table = region.grid_origin_T + region.grid_mm * Eigen::Vector2d(i, -j);
    const Eigen::Vector2d px = camera.PixelOfTable(table);
    u0 = std::min(u0, px.x()), u1 = std::max(u1, px.x());
    v0 = std::min(v0, px.y()), v1 = std::max(v1, px.y());
  }
  return {static_cast<int>(std::floor(u0)), static_cast<int>(std::floor(v0)),
          static_cast<int>(std::ceil(u1 - u0)), static_cast<int>(std::ceil(v1 - v0))};
}

// The largest part of a coverage that `prediction` leaves unexplained, once the band along
// its outline and strips up to 4 px wide (a wall predicted a little off) are opened away: a
// touching neighbour's share of the blob, or nothing.
struct Leftover {
  cv::Mat mask;     // coverage-sized, 255 in the part grown by 2 px (its soft edge), else 0
  int area_px = 0;  // thresholded, before growing
};

Leftover LeftoverOf(const Coverage& cov, const std::vector<std::uint8_t>& prediction) {
  const cv::Mat predicted(cov.height, cov.width, CV_8U,
                          const_cast<std::uint8_t*>(prediction.data()));
  cv::Mat grown;
  cv::dilate(predicted, grown, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat left(cov.height, cov.width, CV_8U);
  for (size_t i = 0; i < cov.c.size(); ++i) {
    left.data[i] = cov.c[i] >= 0.5f && grown.data[i] == 0 ? 255 : 0;
  }
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  cv::morphologyEx(left, left, cv::MORPH_OPEN, disc);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(left, labels, stats, centroids, 8, CV_32S);
  Leftover out;
  int largest = 0;
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) > out.area_px) {
      out.area_px = stats.at<int>(k, cv::CC_STAT_AREA);
      largest = k;
    }
  }
  if (largest == 0) return out;
  cv::compare(labels, largest, out.mask, cv::CMP_EQ);
  cv::dilate(out.mask, out.mask, disc);
  out.mask.setTo(0, grown);
  return out;
}

// The coverage where `mask` is set, and its moments: one part of a blob taken on its own.
Coverage Within(const Coverage& coverage, const cv::Mat& mask, int max_order) {
  Coverage part = coverage;
  for (size_t i = 0; i < part.c.size(); ++i) {
    if (mask.data[i] != 0) continue;
    part.c[i] = 0;
    if (!part.inside.empty()) part.inside[i] = 0;
  }
  part.moments = MomentsOf(part.c.data(), part.width, part.height, part.width, {0, 0}, max_order);
  return part;
}

// The blob's pieces (Blob::labels) over its coverage's grid, each grown by 2 px (its soft
// edge) without taking its neighbours' pixels.
std::vector<cv::Mat> PieceMasks(const Blob& blob, const Region& region, const CameraModel& camera,
                                const Coverage& cov) {
  std::vector<cv::Mat> masks(blob.pieces.size());
  for (cv::Mat& m : masks) m = cv::Mat::zeros(cov.height, cov.width, CV_8U);
  cv::Mat any = cv::Mat::zeros(cov.height, cov.width, CV_8U);
  for (int j = 0; j < cov.height; ++j) {
    for (int i = 0; i < cov.width; ++i) {
      Eigen::Vector2d px(region.x0 + i, region.y0 + j);
      if (region.rectified) {
        px = camera.PixelOfTable(region.grid_origin_T +
                                 region.grid_mm * Eigen::Vector2d(i + 0.5, -(j + 0.5))) -
             Eigen::Vector2d(0.5, 0.5);
      }
      const int u = static_cast<int>(std::lround(px.x())) - blob.x;
      const int v = static_cast<int>(std::lround(px.y())) - blob.y;
      if (u < 0 || v < 0 || u >= blob.width || v >= blob.height) continue;
      const int label = blob.labels[static_cast<size_t>(v) * blob.width + u];
      if (label < 1 || label > static_cast<int>(masks.size())) continue;
      masks[static_cast<size_t>(label - 1)].at<std::uint8_t>(j, i) = 255;
      any.at<std::uint8_t>(j, i) = 255;
    }
  }
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  for (cv::Mat& m : masks) {
    cv::Mat grown;
    cv::dilate(m, grown, disc);
    grown.setTo(0, any - m);  // not into another piece
    m = grown;
  }
  return masks;
}

// What explaining a blob's coverage as one part found (MatchFrame).
enum class Verdict { kOnePart, kUnexplained, kMoreThanOne };

}  // namespace

core::Result<MatchResult> MatchFrame(const IndexSnapshot& index, const CameraModel& camera,
                                     GrayView frame, const MatchOptions& match_options) {
  const MatchOptions& options = match_options;
  core::Stopwatch total;
  MatchResult result;
  result.width_px = frame.width;
  result.height_px = frame.height;
  std::vector<const ModelIndex*> models;
  if (options.model_ids.empty()) {
    for (const auto& [id, model] : index.models) models.push_back(model.get());
  } else {
    for (const std::string& id : options.model_ids) {
      const auto it = index.models.find(id);
      if (it == index.models.end()) {
        return core::NotFoundError("model", "model " + id +
                                                " has no match index (unknown, or "
                                                "its poses are not computed yet)");
      }
      models.push_back(it->second.get());
    }
  }
  const int max_order = NeededOrder(models);

  core::Stopwatch lap;
  SegmentOptions seg_options;
  seg_options.polarity =
      options.polarity != Polarity::kAuto ? options.polarity : camera.calibration().polarity;
  seg_options.background = options.background;
  seg_options.background_low = options.background_low;
  seg_options.min_area_px = options.min_area_px;
  seg_options.threads = options.threads;
  POSEDB_ASSIGN_OR_RETURN(Segmentation seg, Segment(frame, seg_options));
  result.polarity = seg.polarity;
  result.timing.segment_ms = lap.Lap();

  const int margin = 3 * options.band_px + 4 + 2 * seg.factor;
  const Eigen::Vector2d nadir_T = camera.NadirTable(frame.width, frame.height);
  const std::optional<Eigen::Vector3d> centre_T = camera.CameraCentre_T();
  const double camera_height = camera.calibration().height_mm;
  const int blob_limit = std::max(4 * options.max_parts, options.max_parts + 8);
  // Half the smallest silhouette any candidate shows from above: what a touching neighbour
  // leaves of a blob at least, beside a fitted part.
  double min_part_mm2 = std::numeric_limits<double>::infinity();
  for (const ModelIndex* model : models) {
    for (const PoseTemplate& t : model->poses) {
      min_part_mm2 = std::min(min_part_mm2, 0.5 * t.area_mm2);
    }
  }
  auto match_blob = [&](Blob& blob, BlobOutcome& result) {
    core::Stopwatch lap;
    const std::array<int, 4> bbox = {blob.x, blob.y, blob.width, blob.height};
    const double blob_mm2 =
        blob.area_px *
        std::abs(
            camera.Jacobian({blob.x + blob.width / 2.0, blob.y + blob.height / 2.0}).determinant());
    if (blob.reason == BlobReason::kPartlyOutsideFrame) {
      result.unmatched.push_back({bbox, blob_mm2, "touches_border", 0});
      return;
    }
    // When no model explains the blob, its silhouette's reason (touching, unknown_shape) says
    // why better than the matcher's own.
    auto unexplained = [&blob](const char* matcher_reason) {
      return blob.reason == BlobReason::kNone ? std::string(matcher_reason)
                                              : std::string(BlobReasonName(blob.reason));
    };
    if (models.empty()) {
      result.unmatched.push_back({bbox, blob_mm2, "no_candidate", 0});
      return;
    }
    // Measure.
    lap.Lap();
    const cv::Rect roi = cv::Rect(blob.x - margin, blob.y - margin, blob.width + 2 * margin,
                                  blob.height + 2 * margin) &
                         cv::Rect(0, 0, frame.width, frame.height);
    // The segmentation's measurement where it fits (frame pixels, the same band), else anew.
    BlobRegion& measured = blob.measured;
    const bool reuse =
        measured.band_px == options.band_px &&
        LocallySimilar(camera, cv::Rect(measured.x, measured.y, measured.coverage.width,
                                        measured.coverage.height));
    const Region region = reuse ? MeasuredRegion(measured, seg)
                                : MakeRegion(frame, options.background, seg, camera, roi);
    CoverageOptions cov_options;
    cov_options.band_px = options.band_px;
    cov_options.contrast = seg.contrast;
    auto blob_coverage = reuse
                             ? MeasuredCoverage(measured, max_order)
                             : MeasureCoverage(region.canonical.data(), region.width, region.height,
                                               region.threshold, cov_options, max_order);
    if (!blob_coverage.ok()) {
      result.timing.measure_ms += lap.Lap();
      result.unmatched.push_back({bbox, blob_mm2,
                                  blob_coverage.status().reason() == kReasonLowContrast
                                      ? std::string(kReasonLowContrast)
                                      : unexplained("no_candidate"),
                                  0});
      return;
    }
    // Explains `coverage` (the blob's, or what one part's fit leaves of it) as one part:
    // appends its match to `result` (kOnePart) or why not (kUnexplained). With `may_split`,
    // a fit that leaves a part-sized area unexplained while its own silhouette is covered
    // appends nothing (kMoreThanOne). `prediction`, when given, receives the fitted part's
    // silhouette (coverage-sized, 1 where it is seen) for kMoreThanOne, and for kOnePart of a
    // piece (not `may_split`), which the split needs: a whole blob explained as one part
    // projects nothing more.
    auto explain = [&](const Coverage* coverage, bool may_split, BlobOutcome& result,
                       std::vector<std::uint8_t>* prediction) -> Verdict {
      TablePart part;
      part.coverage = &*coverage;
      const Eigen::Vector2d centroid_region = coverage->moments.centroid;
      Eigen::Vector2d centroid_px;
      if (region.rectified) {
        part.A << region.grid_mm, 0, 0, -region.grid_mm;
        part.b = region.grid_origin_T;
        part.centroid_T = part.A * centroid_region + part.b;
        centroid_px = camera.PixelOfTable(part.centroid_T);
      } else {
        centroid_px = centroid_region + Eigen::Vector2d(region.x0, region.y0);
        part.centroid_T = camera.TableOfPixel(centroid_px);
        part.A = camera.Jacobian(centroid_px);
        part.b = part.centroid_T - part.A * centroid_region;
      }
      ToTable(coverage->moments, part.A, &part);
      result.timing.measure_ms += lap.Lap();
      Scorer scorer(part, centre_T, centre_T ? FactorFor(*coverage, kFineCells) : 1);

      // Classify: invariants, then angles, then placement scores.
      std::vector<Hypothesis> poses;
      for (const ModelIndex* model : models) {
        for (const PoseTemplate& t : model->poses) {
          const auto [low, high] = scorer.AreaRange(t);
          if (part.area_mm2 < 0.7 * low || part.area_mm2 > 1.45 * high) continue;
          Hypothesis h;
          h.model = model;
          h.pose = &t;
          h.invariant_distance = InvariantDistance(part, t, std::sqrt(low * high) / t.area_mm2);
          poses.push_back(h);
        }
      }
      if (poses.empty()) {
        result.timing.classify_ms += lap.Lap();
        result.unmatched.push_back({bbox, part.area_mm2, unexplained("no_candidate"), 0});
        return Verdict::kUnexplained;
      }
      std::sort(poses.begin(), poses.end(), [](const Hypothesis& a, const Hypothesis& b) {
        return a.invariant_distance < b.invariant_distance;
      });
      // Through the camera the silhouette of a tall part is not its top view, so its invariants
      // rank it poorly: there every candidate is ranked by a coarse projected score instead.
      if (!scorer.projects() && poses.size() > static_cast<size_t>(kCandidates)) {
        poses.resize(kCandidates);
      }
      std::vector<Hypothesis> hypotheses = AtMomentAngles(part, poses);
      const int stride = !scorer.projects() && coverage->width * coverage->height > 40'000 ? 2 : 1;
      const size_t scored = std::min(
          hypotheses.size(), static_cast<size_t>(scorer.projects() ? kScoredProjected : kScored));
      if (scorer.projects()) {
        hypotheses = CoarseCandidates(part, centre_T, std::move(hypotheses), *coverage);
        for (size_t k = 0; k < std::min(hypotheses.size(), scored); ++k) {
          // Where walls dominate the orientation a step on the fine grid can overshoot (a box
          // on its end from IoU 0.95 on the coarse grid to 0.85, 9 degrees off, and offered so
          // as its twin's alternative): the coarse placement is then kept.
          const Hypothesis coarse = hypotheses[k];
          scorer.Polish(&hypotheses[k], 1);
          if (hypotheses[k].iou < coarse.iou - kOvershootIou) {
            hypotheses[k] = coarse;
            scorer.Polish(&hypotheses[k], 0);
          }
        }
      } else {
        std::sort(hypotheses.begin(), hypotheses.end(),
                  [](const Hypothesis& a, const Hypothesis& b) {
                    return a.residual + a.invariant_distance < b.residual + b.invariant_distance;
                  });
        for (size_t k = 0; k < scored; ++k) scorer.Evaluate(&hypotheses[k], stride);
      }
      hypotheses.resize(scored);
      std::sort(hypotheses.begin(), hypotheses.end(), [](const Hypothesis& a, const Hypothesis& b) {
        return a.difference_px2 < b.difference_px2;
      });
      Hypothesis best = hypotheses.front();
      if (stride != 1) ScorePlacement(part, &best, 1);
      const double resolution_mm = TwinResolutionMm(part);
      // Where the walls dominate, the middle grid's angle search lands a degree or two off
      // (a 58 mm tall printer part 2.1 degrees, 0.9 mm at its ends); on the fine grid the true
      // angle scores better, so the best is searched there, in steps down to the turn that
      // moves the part's ends by half a pixel, in at most kFineAngleTrials trials. A small
      // part is left alone: a turn it cannot show would follow the noise; so is a piece of a
      // split blob, whose coverage is only what the other piece's fit leaves (searched, an L
      // bracket came to span a corner bracket and a box at IoU 0.86).
      const auto search_fine_angle = [&](Hypothesis* h) {
        const double extent_mm = 2 * std::sqrt(h->pose->area_mm2 / kPi);
        const double last_step_deg = 0.5 * part.mm_per_px / extent_mm * 180 / kPi;
        if (may_split && last_step_deg <= 0.5) {
          scorer.SearchAngle(h, 1, std::max(0.25, last_step_deg), kFineAngleTrials);
        }
      };
      // Through the camera the walls may fit a twin where they do not fit the best from above
      // (a corner bracket and its mirror image): each twin is placed before the fit is judged,
      // so that the wrong twin's leftover is not taken for a neighbour.
      std::vector<Hypothesis> twins;
      if (scorer.projects()) {
        for (int twin : best.model->TwinsOf(best.pose->pose_index, resolution_mm)) {
          const PoseTemplate* t = best.model->Pose(twin);
          if (t == nullptr) continue;
          Hypothesis h;
          h.model = best.model;
          h.pose = t;
          // A twin looks from above as the best does: its moment angles suffice.
          std::vector<Hypothesis> trials =
              CoarseCandidates(part, centre_T, AtMomentAngles(part, {h}), *coverage, 0, 1);
          if (trials.empty()) continue;
          scorer.Polish(&trials.front(), 1);
          twins.push_back(trials.front());
        }
        const auto better = std::min_element(twins.begin(), twins.end(), ByMisfit);
        if (better != twins.end() && better->difference_px2 < best.difference_px2) {
          std::swap(*better, best);
        }
        search_fine_angle(&best);
        // The closest twin is offered as the first alternative, with its placement, which
        // deserves the same search (a corner bracket's mirror image came 3 degrees off the
        // best's); the others, a nut's five other sides, cost too much for what they add.
        const auto closest = std::min_element(twins.begin(), twins.end(), ByMisfit);
        if (closest != twins.end()) search_fine_angle(&*closest);
      }
      const double outline_px = best.pose->perimeter_mm * best.scale / part.mm_per_px;
      const bool whole = blob.reason != BlobReason::kTouching || best.iou >= kWholeTouchingScore ||
                         best.difference_px2 <= kWholeTouchingMisfitPx * outline_px;
      const double excess_px = best.excess_px2 / outline_px;
      const double deficit_px = (best.difference_px2 - best.excess_px2) / outline_px;
      // A fit that leaves more than a band unexplained may leave a part-sized area: a
      // neighbour that touches it.
      std::vector<std::uint8_t> fitted;
      double leftover_mm2 = 0;
      if (excess_px > kOnePartExcessPx || !whole) {
        fitted = PredictedMask(part, best, centre_T);
        leftover_mm2 = LeftoverOf(*coverage, fitted).area_px * std::abs(part.A.determinant());
      }
      const bool another_part = leftover_mm2 >= min_part_mm2;
      const bool split_first = may_split && deficit_px <= kOnePartDeficitPx && another_part;
      // A fit this close is the part's own answer should its leftover explain nothing: it is
      // then the columns' error along a tall part's walls, not a neighbour. The answer is built
      // as a fallback while the leftover is tried as a second part.
      const bool fallback = split_first && best.iou >= kLeftoverIsErrorScore;
      if (split_first && !fallback) {
        if (prediction != nullptr) *prediction = std::move(fitted);
        result.timing.classify_ms += lap.Lap();
        return Verdict::kMoreThanOne;
      }
      if (fallback && prediction != nullptr) *prediction = fitted;
      if (best.iou < options.min_score || !whole) {
        result.timing.classify_ms += lap.Lap();
        result.unmatched.push_back({bbox, part.area_mm2, unexplained("low_score"), best.iou});
        return Verdict::kUnexplained;
      }
      if (!fallback && (another_part || deficit_px > kOnePartDeficitPx)) {
        result.timing.classify_ms += lap.Lap();
        const std::string reason = another_part ? std::string(BlobReasonName(BlobReason::kTouching))
                                                : unexplained("low_score");
        result.unmatched.push_back({bbox, part.area_mm2, reason, best.iou});
        return Verdict::kUnexplained;
      }
      if (prediction != nullptr && !may_split) {
        *prediction = fitted.empty() ? PredictedMask(part, best, centre_T) : std::move(fitted);
      }

      // Ambiguity: the same model's poses that differ by less than the camera resolves, and any
      // hypothesis that scores within the noise of the best.
      // Through the camera the prediction carries the columns' and the rasterisation's own
      // error (half a pixel along the outline): a wider tie, so that placements it cannot
      // separate stay alternatives rather than a confident guess.
      const double tie_px2 = ((scorer.projects() ? 0.3 : 0.1) * outline_px + 4) * stride * stride;
      std::vector<Hypothesis> tied = std::move(twins);  // through the camera: placed above
      const std::vector<int> unplaced_twins =
          scorer.projects() ? std::vector<int>()
                            : best.model->TwinsOf(best.pose->pose_index, resolution_mm);
      for (int twin : unplaced_twins) {
        const PoseTemplate* t = best.model->Pose(twin);
        if (t == nullptr) continue;
        Hypothesis h;
        h.model = best.model;
        h.pose = t;
        Hypothesis chosen;
        const auto angles = AngleHypotheses(part, *t, 3);
        for (const auto& [residual, theta] : angles) {
          Hypothesis trial = h;
          trial.theta = theta;
          trial.residual = residual;
          scorer.Evaluate(&trial, stride);
          if (trial.difference_px2 < chosen.difference_px2) chosen = trial;
        }
        if (chosen.pose != nullptr) tied.push_back(chosen);
      }
      for (size_t k = 1; k < hypotheses.size(); ++k) {
        const Hypothesis& h = hypotheses[k];
        if (h.model == best.model && h.pose == best.pose) continue;
        const bool already = std::any_of(tied.begin(), tied.end(), [&](const Hypothesis& t) {
          return t.model == h.model && t.pose == h.pose;
        });
        if (!already && h.difference_px2 - hypotheses.front().difference_px2 < tie_px2) {
          tied.push_back(h);
        }
      }
      // Among exact twins of the same model the lowest pose index is reported (the scores
      // between them are noise); the others become alternatives. Through the camera the walls
      // tell twins apart, and the best projected score stays first (KeepTiedProjections).
      for (Hypothesis& t : tied) {
        if (!scorer.projects() && t.model == best.model &&
            t.pose->pose_index < best.pose->pose_index &&
            t.difference_px2 - best.difference_px2 < tie_px2) {
          if (stride != 1) ScorePlacement(part, &t, 1);
          std::swap(t, best);
        }
      }
      double next_iou = 0;
      for (const Hypothesis& h : hypotheses) {
        if (h.model == best.model && h.pose == best.pose) continue;
        const bool is_tied = std::any_of(tied.begin(), tied.end(), [&](const Hypothesis& t) {
          return t.model == h.model && t.pose == h.pose;
        });
        if (!is_tied) next_iou = std::max(next_iou, h.iou);
      }

      // Every placement the silhouette cannot tell apart: the best hypothesis, the other
      // rotations its silhouette allows where the part's visible shape does not repeat, and the
      // tied poses with theirs. Inner edges of the shaded renders may still decide.
      struct Option {
        Hypothesis h;
        double extra = 0;  // further rotation (rad)
        double support = 0;
      };
      std::vector<Option> placements;
      auto add_placements = [&](const Hypothesis& h) {
        const int ns = h.pose->silhouette_order;
        const int nh = std::max(1, h.pose->symmetry_order);
        placements.push_back({h, 0, 0});
        if (ns <= 1 || ns == nh) return;
        for (int k = 1; k < ns / nh; ++k) placements.push_back({h, 2 * kPi * k / ns, 0});
      };
      // A projected placement keeps its angle: turning it by the silhouette's symmetry would
      // move its walls (a standing bracket's leg to the other end); `placed` reduces the angle
      // by the part's own symmetry only.
      if (!best.projected) best.theta = ReducedAngle(best.theta, best.pose->silhouette_order);
      add_placements(best);
      for (const Hypothesis& t : tied) {
        if (!(t.model == best.model && t.pose == best.pose)) add_placements(t);
      }
      if (placements.size() > 1 && scorer.projects()) {
        KeepTiedProjections(scorer, tie_px2, placements);
      }
      if (placements.size() > 1) {
        ResolveByInnerEdges(part, region, *coverage, placements, match_options.band_px, tie_px2);
      }
      // The rest frame placement of an option, with the angle reduced by the part's symmetry.
      auto placed = [&](const Option& o, double* theta_out) {
        Hypothesis moved = o.h;
        moved.theta = o.h.theta + o.extra;
        if (o.h.projected) {
          *theta_out = ReducedAngle(moved.theta, o.h.pose->symmetry_order);
          return Eigen::Vector2d(o.h.footprint_T -
                                 Eigen::Rotation2Dd(*theta_out) * o.h.pose->centroid_R);
        }
        Place(part, &moved);
        Eigen::Vector2d origin = moved.origin_T;
        if (camera_height > 0) {
          origin = ParallaxCorrected(origin, nadir_T, camera_height, 0.5 * o.h.pose->top_height_mm);
        }
        *theta_out = ReducedAngle(moved.theta, o.h.pose->symmetry_order);
        return origin;
      };
      const Option& primary = placements.front();
      PartMatch match;
      match.model_id = primary.h.model->model_id;
      match.pose_index = primary.h.pose->pose_index;
      match.symmetry_order = primary.h.pose->symmetry_order;
      match.silhouette_order = primary.h.pose->silhouette_order;
      match.score = primary.h.iou;
      match.bbox_px = bbox;
      match.area_mm2 = part.area_mm2;
      match.scale = primary.h.scale;
      match.centroid_px = centroid_px;
      double theta = 0;
      const Eigen::Vector2d origin = placed(primary, &theta);
      match.x_mm = origin.x();
      match.y_mm = origin.y();
      match.theta_deg = theta * 180 / kPi;
      match.T_world = WorldOf(camera, origin, theta, *primary.h.pose);
      for (size_t k = 1; k < placements.size(); ++k) {
        const Option& o = placements[k];
        PoseAlternative alt;
        alt.model_id = o.h.model->model_id;
        alt.pose_index = o.h.pose->pose_index;
        double alt_theta = 0;
        const Eigen::Vector2d alt_origin = placed(o, &alt_theta);
        alt.x_mm = alt_origin.x();
        alt.y_mm = alt_origin.y();
        alt.theta_deg = alt_theta * 180 / kPi;
        alt.T_world = WorldOf(camera, alt_origin, alt_theta, *o.h.pose);
        alt.score = o.h.iou;
        match.alternatives.push_back(alt);
        if (o.h.model == primary.h.model && o.h.pose != primary.h.pose &&
            std::find(match.ambiguous_with.begin(), match.ambiguous_with.end(), alt.pose_index) ==
                match.ambiguous_with.end()) {
          match.ambiguous_with.push_back(alt.pose_index);
        }
      }
      match.ambiguous = !match.alternatives.empty() || (primary.h.pose->silhouette_order == 0 &&
                                                        primary.h.pose->symmetry_order != 0);
      match.margin = match.ambiguous ? 0.0 : best.iou - next_iou;
      result.parts.push_back(std::move(match));
      result.timing.classify_ms += lap.Lap();
      return fallback ? Verdict::kMoreThanOne : Verdict::kOnePart;
    };
    // Explains each of `parts` (coverage-sized masks) as one part, or nothing.
    auto explain_each = [&](const std::vector<cv::Mat>& parts) {
      std::vector<PartMatch> found;
      for (const cv::Mat& mask : parts) {
        const Coverage piece = Within(*blob_coverage, mask, max_order);
        BlobOutcome outcome;
        const Verdict v = piece.moments.area > 0 ? explain(&piece, false, outcome, nullptr)
                                                 : Verdict::kUnexplained;
        result.timing.classify_ms += outcome.timing.classify_ms;
        if (v != Verdict::kOnePart) return false;
        outcome.parts.front().bbox_px = FrameBox(piece, region, camera);
        found.push_back(std::move(outcome.parts.front()));
      }
      for (PartMatch& m : found) result.parts.push_back(std::move(m));
      return true;
    };
    BlobOutcome whole;
    std::vector<std::uint8_t> first_prediction;
    const Verdict verdict = explain(&*blob_coverage, true, whole, &first_prediction);
    result.timing.measure_ms += whole.timing.measure_ms;
    result.timing.classify_ms += whole.timing.classify_ms;
    if (verdict == Verdict::kOnePart) {
      for (PartMatch& m : whole.parts) result.parts.push_back(std::move(m));
      return;
    }
    // The segmentation's pieces where it split the blob at a neck, each explained on its own.
    if (blob.pieces.size() >= 2 && explain_each(PieceMasks(blob, region, camera, *blob_coverage))) {
      return;
    }
    if (verdict == Verdict::kUnexplained) {
      for (UnmatchedBlob& u : whole.unmatched) result.unmatched.push_back(std::move(u));
      return;
    }
    // Two touching parts: the second is what the first's fit leaves, explained on its own; the
    // first is then explained again without the second. Either fails: the blob is touching.
    const Coverage second_coverage =
        Within(*blob_coverage, LeftoverOf(*blob_coverage, first_prediction).mask, max_order);
    BlobOutcome second;
    std::vector<std::uint8_t> second_prediction;
    const Verdict second_verdict =
        second_coverage.moments.area > 0
            ? explain(&second_coverage, false, second, &second_prediction)
            : Verdict::kUnexplained;
    result.timing.classify_ms += second.timing.classify_ms;
    if (second_verdict == Verdict::kOnePart) {
      const Coverage first_coverage =
          Within(*blob_coverage, LeftoverOf(*blob_coverage, second_prediction).mask, max_order);
      BlobOutcome first;
      const bool explained = first_coverage.moments.area > 0 &&
                             explain(&first_coverage, false, first, nullptr) == Verdict::kOnePart;
      result.timing.classify_ms += first.timing.classify_ms;
      if (explained) {
        first.parts.front().bbox_px = FrameBox(first_coverage, region, camera);
        second.parts.front().bbox_px = FrameBox(second_coverage, region, camera);
        for (BlobOutcome* o : {&first, &second})
          result.parts.push_back(std::move(o->parts.front()));
        return;
      }
    }
    if (!whole.parts.empty()) {  // one part after all: its fit was close (kLeftoverIsErrorScore)
      for (PartMatch& m : whole.parts) result.parts.push_back(std::move(m));
      return;
    }
    result.unmatched.push_back(
        {bbox, blob_mm2, std::string(BlobReasonName(BlobReason::kTouching)), 0});
  };
  // Each blob is matched on its own (they share nothing but the snapshot), on several threads;
  // the answer is assembled in the blobs' order, so it does not depend on the threads.
  const size_t examined = std::min(seg.blobs.size(), static_cast<size_t>(blob_limit));
  std::vector<BlobOutcome> outcomes(examined);
  core::ForEachIndex(examined, options.threads,
                     [&](size_t k) { match_blob(seg.blobs[k], outcomes[k]); });
  for (BlobOutcome& outcome : outcomes) {
    if (static_cast<int>(result.parts.size()) >= options.max_parts) break;
    for (UnmatchedBlob& u : outcome.unmatched) result.unmatched.push_back(std::move(u));
    for (PartMatch& p : outcome.parts) result.parts.push_back(std::move(p));
    result.timing.measure_ms += outcome.timing.measure_ms;
    result.timing.classify_ms += outcome.timing.classify_ms;
  }
  result.timing.total_ms = total.ElapsedMs();
  return result;
}

}  // namespace posedb::vision
