#include "tests/vision/cell_scenes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "vision/pose_index.h"

namespace posedb::testing {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<Eigen::Vector3d> HullVertices_T(const SceneModel& model,
                                            const Eigen::Isometry3d& X_TM) {
  std::vector<Eigen::Vector3d> p_T;
  p_T.reserve(model.rendered.analysis.hull.vertices.size());
  for (const Eigen::Vector3d& p_M : model.rendered.analysis.hull.vertices)
    p_T.push_back(X_TM * p_M);
  return p_T;
}

// The poses of `model` that `choice` allows.
std::vector<int> AllowedPoses(const SceneModel& model, const SceneChoice& choice) {
  std::vector<int> poses;
  for (size_t i = 0; i < model.height_mm.size(); ++i) {
    if (model.height_mm[i] <= choice.max_height_mm) poses.push_back(static_cast<int>(i));
  }
  return poses;
}

std::vector<size_t> AllowedModels(const std::vector<SceneModel>& models,
                                  const SceneChoice& choice) {
  std::vector<size_t> allowed;
  for (size_t m = 0; m < models.size(); ++m) {
    const bool listed =
        choice.models.empty() ||
        std::find(choice.models.begin(), choice.models.end(), m) != choice.models.end();
    if (listed && !AllowedPoses(models[m], choice).empty()) allowed.push_back(m);
  }
  return allowed;
}

// A random model, allowed pose and angle, at the table point seen at a random pixel.
TruePart RandomPart(const std::vector<SceneModel>& models, const CellSetup& setup,
                    const SceneChoice& choice, SceneRandom& random) {
  const std::vector<size_t> allowed = AllowedModels(models, choice);
  const size_t m = allowed[random.Index(allowed.size())];
  const std::vector<int> poses = AllowedPoses(models[m], choice);
  const int pose = poses[random.Index(poses.size())];
  const double theta = random.Uniform(-kPi, kPi);
  const Eigen::Vector2d pixel(random.Uniform(0, setup.camera.width_px),
                              random.Uniform(0, setup.camera.height_px));
  const Eigen::Vector2d p_T = setup.model.TableOfPixel(pixel);
  return Placed(models, m, pose, p_T.x(), p_T.y(), theta);
}

// Whether every hull vertex is seen at least margin_px inside the frame.
bool InFrame(const SceneModel& model, const CellSetup& setup, const TruePart& part, int margin_px) {
  for (const Eigen::Vector3d& p_T : HullVertices_T(model, part.X_TM)) {
    const Eigen::Vector2d px = setup.model.PixelOfPoint(p_T);
    if (!(px.x() >= margin_px && px.y() >= margin_px &&
          px.x() <= setup.camera.width_px - margin_px &&
          px.y() <= setup.camera.height_px - margin_px)) {
      return false;
    }
  }
  return true;
}

// The radius about the rest origin of the footprint and of the hull's vertices projected onto
// the table along the camera's rays (where the camera sees a tall part's top).
double ApparentRadius(const SceneModel& model, const CellSetup& setup, const TruePart& part) {
  const Eigen::Vector2d origin(part.x_mm, part.y_mm);
  double r = 0;
  for (const Eigen::Vector3d& p_T : HullVertices_T(model, part.X_TM)) {
    const Eigen::Vector2d seen = setup.model.TableOfPixel(setup.model.PixelOfPoint(p_T));
    r = std::max({r, (p_T.head<2>() - origin).norm(), (seen - origin).norm()});
  }
  return r;
}

// Andrew's monotone chain: the convex hull of 2-D points, counter-clockwise.
std::vector<Eigen::Vector2d> ConvexHull2d(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], p[i - 1]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  hull.resize(k > 1 ? k - 1 : k);
  return hull;
}

std::vector<Eigen::Vector2d> Footprint(const SceneModel& model, const TruePart& part) {
  std::vector<Eigen::Vector2d> xy;
  for (const Eigen::Vector3d& p_T : HullVertices_T(model, part.X_TM)) xy.push_back(p_T.head<2>());
  return ConvexHull2d(std::move(xy));
}

// The separating-axis gap of two convex polygons (negative when they overlap): over the edge
// normals of both, the largest gap between their projections.
double Gap(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double gap = -std::numeric_limits<double>::infinity();
  for (const auto* poly : {&a, &b}) {
    for (size_t i = 0; i < poly->size(); ++i) {
      const Eigen::Vector2d e = (*poly)[(i + 1) % poly->size()] - (*poly)[i];
      const Eigen::Vector2d n = Eigen::Vector2d(e.y(), -e.x()).normalized();
      double a_lo = 1e18, a_hi = -1e18, b_lo = 1e18, b_hi = -1e18;
      for (const auto& p : a) a_lo = std::min(a_lo, n.dot(p)), a_hi = std::max(a_hi, n.dot(p));
      for (const auto& p : b) b_lo = std::min(b_lo, n.dot(p)), b_hi = std::max(b_hi, n.dot(p));
      gap = std::max({gap, b_lo - a_hi, a_lo - b_hi});
    }
  }
  return gap;
}

// Slides `second` along `direction` from the first's rest origin until the footprints' gap is
// 0 to 0.05 mm. The gap is convex in the distance (a maximum of linear functions), negative
// where the origins coincide and positive beyond both radii, so bisection finds its one zero.
TruePart Touching(const std::vector<SceneModel>& models, const TruePart& first, TruePart second,
                  const Eigen::Vector2d& direction) {
  const std::vector<Eigen::Vector2d> a = Footprint(models[first.model], first);
  double lo = 0;
  double hi = models[first.model].radius_mm[static_cast<size_t>(first.pose)] +
              models[second.model].radius_mm[static_cast<size_t>(second.pose)] + 1;
  for (int k = 0; k < 60; ++k) {
    const double d = 0.5 * (lo + hi);
    const Eigen::Vector2d p = Eigen::Vector2d(first.x_mm, first.y_mm) + d * direction;
    second = Placed(models, second.model, second.pose, p.x(), p.y(), second.theta_rad);
    const double gap = Gap(a, Footprint(models[second.model], second));
    if (gap >= 0 && gap <= 0.05) break;
    (gap < 0 ? lo : hi) = d;
  }
  return second;
}

// The rotation angle (rad) of R_pred^T * Rz(a) * R_true at its best a among the pose's
// symmetries about the table normal: a = 2 pi k / order, or any a for order 0, where the
// largest trace of Rz(a) M (M = R_true R_pred^T) is sqrt((M00 + M11)^2 + (M01 - M10)^2) + M22.
double AngleError(const Eigen::Matrix3d& R_pred, const Eigen::Matrix3d& R_true, int order) {
  const Eigen::Matrix3d M = R_true * R_pred.transpose();
  double trace = -1;
  if (order == 0) {
    trace = std::hypot(M(0, 0) + M(1, 1), M(0, 1) - M(1, 0)) + M(2, 2);
  } else {
    for (int k = 0; k < order; ++k) {
      const Eigen::Matrix3d Rz =
          Eigen::AngleAxisd(2 * kPi * k / order, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      trace = std::max(trace, (Rz * M).trace());
    }
  }
  return std::acos(std::clamp((trace - 1) / 2, -1.0, 1.0));
}

// ADD-S: the mean over the true hull's vertices of the distance to the nearest predicted one.
double AddS(const std::vector<Eigen::Vector3d>& truth, const std::vector<Eigen::Vector3d>& pred) {
  double sum = 0;
  for (const Eigen::Vector3d& p : truth) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& q : pred) best = std::min(best, (p - q).squaredNorm());
    sum += std::sqrt(best);
  }
  return truth.empty() ? 0 : sum / static_cast<double>(truth.size());
}

const SceneModel* ModelById(const std::vector<SceneModel>& models, const std::string& id) {
  for (const SceneModel& m : models) {
    if (m.index.model_id == id) return &m;
  }
  return nullptr;
}

int SymmetryOrder(const SceneModel& model, int pose) {
  for (const vision::PoseTemplate& t : model.index.poses) {
    if (t.pose_index == pose) return t.symmetry_order;
  }
  return 1;
}

Eigen::Isometry3d IsometryOf(const Eigen::Matrix4d& T) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = T.topLeftCorner<3, 3>();
  X.translation() = T.topRightCorner<3, 1>();
  return X;
}

// The reported placement, or the alternative that is the true pose (nearest the truth), and
// the model it places.
struct Chosen {
  Eigen::Isometry3d X_TM;
  const SceneModel* model;
};
Chosen ChosenPlacement(const std::vector<SceneModel>& models, const vision::PartMatch& m,
                       const SceneModel& truth_model, const TruePart& truth) {
  const std::string& id = truth_model.index.model_id;
  if (m.model_id == id && m.pose_index == truth.pose) return {IsometryOf(m.T_world), &truth_model};
  const vision::PoseAlternative* best = nullptr;
  double best_d = std::numeric_limits<double>::infinity();
  for (const vision::PoseAlternative& a : m.alternatives) {
    if (a.model_id != id || a.pose_index != truth.pose) continue;
    const double d = std::hypot(a.x_mm - truth.x_mm, a.y_mm - truth.y_mm);
    if (d < best_d) best_d = d, best = &a;
  }
  if (best != nullptr) return {IsometryOf(best->T_world), &truth_model};
  const SceneModel* reported = ModelById(models, m.model_id);
  return {IsometryOf(m.T_world), reported ? reported : &truth_model};
}

// The true pose reported, among the same model's ambiguous poses, or offered as an alternative
// (also when another model's look-alike is reported).
bool PoseRight(const vision::PartMatch& m, const SceneModel& model, int pose) {
  const bool same_model = m.model_id == model.index.model_id;
  if (same_model && m.pose_index == pose) return true;
  if (same_model &&
      std::find(m.ambiguous_with.begin(), m.ambiguous_with.end(), pose) != m.ambiguous_with.end()) {
    return true;
  }
  return std::any_of(m.alternatives.begin(), m.alternatives.end(), [&](const auto& a) {
    return a.model_id == model.index.model_id && a.pose_index == pose;
  });
}

// The reason of the unmatched blob whose box holds the pixel of the part's COM.
std::string UnmatchedReason(const CellSetup& setup, const Eigen::Vector3d& com_T,
                            const vision::MatchResult& result) {
  const Eigen::Vector2d px = setup.model.PixelOfPoint(com_T);
  for (const vision::UnmatchedBlob& b : result.unmatched) {
    if (px.x() >= b.bbox_px[0] && px.x() <= b.bbox_px[0] + b.bbox_px[2] && px.y() >= b.bbox_px[1] &&
        px.y() <= b.bbox_px[1] + b.bbox_px[3]) {
      return b.reason;
    }
  }
  return "no_blob";
}

const vision::PartMatch* Nearest(const vision::MatchResult& result, const Eigen::Vector2d& p,
                                 double within_mm) {
  const vision::PartMatch* best = nullptr;
  double best_d = within_mm;
  for (const vision::PartMatch& m : result.parts) {
    const double d = std::hypot(m.x_mm - p.x(), m.y_mm - p.y());
    if (d < best_d) best_d = d, best = &m;
  }
  return best;
}

PartOutcome OutcomeOf(const std::vector<SceneModel>& models, const CellSetup& setup,
                      const TruePart& truth, const vision::MatchResult& result) {
  const SceneModel& model = models[truth.model];
  PartOutcome o;
  const double radius = model.radius_mm[static_cast<size_t>(truth.pose)] + 5;
  o.match = Nearest(result, {truth.x_mm, truth.y_mm}, radius);
  if (o.match == nullptr) {
    o.unmatched_reason = UnmatchedReason(setup, ComOf(model, truth.X_TM), result);
    return o;
  }
  o.right_model = o.match->model_id == model.index.model_id;
  o.pose_right = PoseRight(*o.match, model, truth.pose);
  o.ambiguous = o.match->ambiguous;
  const Chosen pred = ChosenPlacement(models, *o.match, model, truth);
  const Eigen::Isometry3d& X_pred = pred.X_TM;
  o.add_s_mm = AddS(HullVertices_T(model, truth.X_TM), HullVertices_T(*pred.model, X_pred));
  o.com_error_mm =
      (ComOf(*pred.model, X_pred).head<2>() - ComOf(model, truth.X_TM).head<2>()).norm();
  o.angle_error_deg =
      AngleError(X_pred.linear(), truth.X_TM.linear(), SymmetryOrder(model, truth.pose)) * 180 /
      kPi;
  return o;
}

}  // namespace

SceneModel SceneModelOf(const std::string& name, RenderedPart rendered) {
  SceneModel model;
  model.name = name;
  model.rendered = std::move(rendered);
  auto index = vision::BuildModelIndex("m_" + name, "scene", model.rendered.pose_renders);
  if (!index.ok()) {
    ADD_FAILURE() << name << ": " << index.status();
    return model;
  }
  model.index = std::move(*index);
  for (const geometry::Pose& pose : model.rendered.analysis.poses.poses) {
    double r = 0;
    double h = 0;
    for (const Eigen::Vector3d& p_M : model.rendered.analysis.hull.vertices) {
      const Eigen::Vector3d p_R = pose.X_RM * p_M;
      r = std::max(r, p_R.head<2>().norm());
      h = std::max(h, p_R.z());
    }
    model.radius_mm.push_back(r);
    model.height_mm.push_back(h);
  }
  return model;
}

vision::IndexSnapshot SnapshotOf(const std::vector<SceneModel>& models) {
  vision::IndexSnapshot snapshot;
  for (const SceneModel& m : models) {
    snapshot.models[m.index.model_id] = std::make_shared<const vision::ModelIndex>(m.index);
  }
  snapshot.version = 1;
  return snapshot;
}

CellSetup CellSetupOf(double height_mm, double tilt_deg, double k1, double focal_px, int width_px,
                      int height_px) {
  CellCamera camera;
  camera.width_px = width_px;
  camera.height_px = height_px;
  camera.intrinsics = {focal_px, focal_px, (width_px - 1) / 2.0, (height_px - 1) / 2.0};
  camera.distortion = {k1, 0, 0, 0};
  camera.X_CT = CameraOverTable(height_mm, tilt_deg);
  auto model = vision::CameraModel::Create(PerspectiveCalibration(camera));
  if (!model.ok()) ADD_FAILURE() << model.status();
  return {camera, std::move(*model), tilt_deg, k1};
}

TruePart Placed(const std::vector<SceneModel>& models, size_t model, int pose, double x_mm,
                double y_mm, double theta_rad) {
  TruePart p{model, pose, x_mm, y_mm, theta_rad, Eigen::Isometry3d::Identity()};
  p.X_TM = Eigen::Translation3d(x_mm, y_mm, 0) *
           Eigen::AngleAxisd(theta_rad, Eigen::Vector3d::UnitZ()) *
           models[model].rendered.analysis.poses.poses[static_cast<size_t>(pose)].X_RM;
  return p;
}

// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
// OOPSLA 2014).
std::uint64_t SceneRandom::Next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double SceneRandom::Uniform(double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(Next() >> 11) * 0x1.0p-53;
}

size_t SceneRandom::Index(size_t n) { return static_cast<size_t>(Next() % n); }

std::vector<TruePart> IsolatedParts(const std::vector<SceneModel>& models, const CellSetup& setup,
                                    const SceneChoice& choice, int count, double gap_mm,
                                    SceneRandom& random) {
  std::vector<TruePart> parts;
  std::vector<double> radii;
  for (int tries = 0; tries < 400 && static_cast<int>(parts.size()) < count; ++tries) {
    const TruePart p = RandomPart(models, setup, choice, random);
    if (!InFrame(models[p.model], setup, p, choice.margin_px)) continue;
    const double r = ApparentRadius(models[p.model], setup, p);
    bool apart = true;
    for (size_t k = 0; k < parts.size() && apart; ++k) {
      apart = std::hypot(p.x_mm - parts[k].x_mm, p.y_mm - parts[k].y_mm) >= r + radii[k] + gap_mm;
    }
    if (!apart) continue;
    parts.push_back(p);
    radii.push_back(r);
  }
  return parts;
}

std::vector<TruePart> TouchingPair(const std::vector<SceneModel>& models, const CellSetup& setup,
                                   const SceneChoice& choice, SceneRandom& random) {
  for (int tries = 0; tries < 200; ++tries) {
    const TruePart first = RandomPart(models, setup, choice, random);
    const double phi = random.Uniform(-kPi, kPi);
    const TruePart second = Touching(models, first, RandomPart(models, setup, choice, random),
                                     {std::cos(phi), std::sin(phi)});
    if (InFrame(models[first.model], setup, first, choice.margin_px) &&
        InFrame(models[second.model], setup, second, choice.margin_px)) {
      return {first, second};
    }
  }
  return {};
}

SceneLook RandomLook(SceneRandom& random) {
  SceneLook look;
  look.table_albedo = random.Uniform(0.65, 0.85);
  look.part_albedo = random.Uniform(0.2, 0.4);
  const double phi = random.Uniform(-kPi, kPi);
  look.gradient_per_mm = random.Uniform(0, 1e-3) * Eigen::Vector2d(std::cos(phi), std::sin(phi));
  look.gain = random.Uniform(0.85, 1.15);
  look.noise_sigma = random.Uniform(1, 2.5);
  look.blur_sigma_px = random.Uniform(0.6, 1.0);
  return look;
}

CellFrame SceneFrame(const std::vector<SceneModel>& models, const CellSetup& setup,
                     const std::vector<TruePart>& parts, const SceneLook& look,
                     std::uint32_t seed) {
  CellScene scene;
  scene.table_albedo = look.table_albedo;
  scene.gradient_per_mm = look.gradient_per_mm;
  for (const TruePart& p : parts) {
    scene.parts.push_back(
        {&models[p.model].rendered.analysis.loaded.mesh, p.X_TM, look.part_albedo});
  }
  CellImaging imaging;
  imaging.gain = look.gain;
  imaging.noise_sigma = look.noise_sigma;
  imaging.blur_sigma_px = look.blur_sigma_px;
  imaging.seed = seed;
  return RenderCellFrame(setup.camera, scene, imaging);
}

vision::GrayImage EmptyTable(const CellSetup& setup, const SceneLook& look, std::uint32_t seed) {
  SceneLook table = look;
  table.gain = 1;
  return SceneFrame({}, setup, {}, table, seed).image;
}

std::vector<PartOutcome> Evaluate(const std::vector<SceneModel>& models, const CellSetup& setup,
                                  const std::vector<TruePart>& parts,
                                  const vision::MatchResult& result) {
  std::vector<PartOutcome> outcomes;
  for (const TruePart& p : parts) outcomes.push_back(OutcomeOf(models, setup, p, result));
  return outcomes;
}

int ConfidentWrong(const std::vector<SceneModel>& models, const std::vector<TruePart>& parts,
                   const vision::MatchResult& result, double com_tolerance_mm) {
  int wrong = 0;
  for (const vision::PartMatch& m : result.parts) {
    if (m.ambiguous) continue;
    const TruePart* nearest = nullptr;
    double best = std::numeric_limits<double>::infinity();
    for (const TruePart& p : parts) {
      const double d = std::hypot(m.x_mm - p.x_mm, m.y_mm - p.y_mm);
      if (d < best) best = d, nearest = &p;
    }
    const SceneModel* reported = ModelById(models, m.model_id);
    if (nearest == nullptr || reported == nullptr) {
      ++wrong;
      continue;
    }
    const SceneModel& truth = models[nearest->model];
    const double com_error =
        (ComOf(*reported, IsometryOf(m.T_world)).head<2>() - ComOf(truth, nearest->X_TM).head<2>())
            .norm();
    wrong += !PoseRight(m, truth, nearest->pose) || com_error > com_tolerance_mm;
  }
  return wrong;
}

Eigen::Vector3d ComOf(const SceneModel& model, const Eigen::Isometry3d& X_TM) {
  return X_TM * model.rendered.analysis.mass.center_of_mass_mm;
}

}  // namespace posedb::testing
