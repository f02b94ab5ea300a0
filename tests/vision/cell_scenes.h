#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tests/support/cell_frames.h"
#include "tests/vision/synthetic.h"
#include "vision/camera.h"
#include "vision/image.h"
#include "vision/match_index.h"
#include "vision/matcher.h"

// Perspective cell scenes with ground truth for the matcher (issue 15, "What must show"):
// models analysed and rendered by posedb as the server does, parts placed in their stable poses
// on the table and drawn by the independent renderer of tests/support/cell_frames.h, and the
// evaluation of vision::MatchFrame's answer against the truth. Shared by
// bench/match_scene_benchmark.cc and tests/vision/match_scene_test.cc.
namespace posedb::testing {

// A model: posedb's analysis and renders, its index, and per pose the footprint's bounding
// radius about the rest origin (mm, the hull's vertices seen from straight above) and height.
struct SceneModel {
  std::string name;
  RenderedPart rendered;
  vision::ModelIndex index;
  std::vector<double> radius_mm;  // per pose
  std::vector<double> height_mm;  // per pose: the hull's top above the table
};

// Analysed, rendered and indexed (model id "m_" + name). Aborts the test (ADD_FAILURE) and
// returns a model without poses when a step fails.
SceneModel SceneModelOf(const std::string& name, RenderedPart rendered);

// The snapshot of every model, as the server's MatchIndex would publish it.
vision::IndexSnapshot SnapshotOf(const std::vector<SceneModel>& models);

// A cell camera `height_mm` above the table origin, tilted `tilt_deg` (towards +x), focal
// length fx = fy = `focal_px`, radial distortion k1 (k2 = p1 = p2 = 0), and posedb's model of
// it (PerspectiveCalibration, so the matcher knows the camera exactly).
struct CellSetup {
  CellCamera camera;
  vision::CameraModel model;
  double tilt_deg = 0;
  double k1 = 0;
};
CellSetup CellSetupOf(double height_mm, double tilt_deg, double k1, double focal_px = 2500,
                      int width_px = 1280, int height_px = 960);

// One part in a scene: model `model` (position in the model list) lying in stable pose `pose`
// with its rest origin (below the COM) at (x_mm, y_mm), turned theta_rad about the table
// normal: X_TM = Trans(x, y, 0) * Rz(theta) * X_RM.
struct TruePart {
  size_t model = 0;
  int pose = 0;
  double x_mm = 0;
  double y_mm = 0;
  double theta_rad = 0;
  Eigen::Isometry3d X_TM = Eigen::Isometry3d::Identity();
};

TruePart Placed(const std::vector<SceneModel>& models, size_t model, int pose, double x_mm,
                double y_mm, double theta_rad);

// Random numbers for scene layout from an explicit seed (docs/STYLE.md rule 17: SplitMix64,
// not std::*_distribution, so every standard library draws the same scenes).
class SceneRandom {
 public:
  explicit SceneRandom(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  double Uniform(double lo, double hi);  // [lo, hi)
  size_t Index(size_t n);                // [0, n)

 private:
  std::uint64_t state_;
};

// Which models and poses a scene may use: poses whose hull is at most max_height_mm tall.
struct SceneChoice {
  std::vector<size_t> models;  // empty: all
  double max_height_mm = 1e9;
  int margin_px = 12;  // every hull vertex this far inside the frame
};

// `count` parts in random models, poses (uniform over the allowed ones), angles and positions
// inside the field of view, isolated: the bounding circles of their apparent footprints (the
// hull's vertices projected onto the table along the camera's rays, so a tall part's top that
// the camera sees displaced outwards counts) at least `gap_mm` apart. Fewer when the frame has
// no room after many tries.
std::vector<TruePart> IsolatedParts(const std::vector<SceneModel>& models, const CellSetup& setup,
                                    const SceneChoice& choice, int count, double gap_mm,
                                    SceneRandom& random);

// Two parts whose footprints (the convex hulls of their hull vertices seen from straight
// above) touch: the second is pushed towards the first along a random direction until the gap
// between the hulls is 0 to 0.05 mm. Empty when no placement fits in the frame after many
// tries.
std::vector<TruePart> TouchingPair(const std::vector<SceneModel>& models, const CellSetup& setup,
                                   const SceneChoice& choice, SceneRandom& random);

// The lighting and sensor of a frame.
struct SceneLook {
  double table_albedo = 0.75;
  double part_albedo = 0.3;
  Eigen::Vector2d gradient_per_mm = Eigen::Vector2d(6e-4, -4e-4);
  double gain = 1;
  double noise_sigma = 1.5;
  double blur_sigma_px = 0.7;
};
SceneLook RandomLook(SceneRandom& random);

// The frame (RenderCellFrame, supersampled 3 x 3) and the empty table under the same light
// (gain 1, its own noise) to register as the background.
CellFrame SceneFrame(const std::vector<SceneModel>& models, const CellSetup& setup,
                     const std::vector<TruePart>& parts, const SceneLook& look, std::uint32_t seed);
vision::GrayImage EmptyTable(const CellSetup& setup, const SceneLook& look, std::uint32_t seed);

// One true part against the answer. The answer's option used for the errors is the reported
// placement, or, when the truth is among its alternatives, that alternative (the errors of a
// right ambiguous answer are those of its right option).
struct PartOutcome {
  const vision::PartMatch* match = nullptr;  // nearest reported part, or none
  std::string unmatched_reason;              // when none: the blob's reason, or "no_blob"
  bool right_model = false;                  // the reported model is the truth's
  bool pose_right = false;     // the true pose reported, in ambiguous_with, or an alternative
  bool ambiguous = false;      // the answer offers other poses or placements
  double add_s_mm = 0;         // mean hull vertex distance to the nearest predicted vertex
  double com_error_mm = 0;     // in the table plane
  double angle_error_deg = 0;  // modulo the pose's symmetry about the table normal
};

// Evaluates every true part; a part is found when a reported part's rest origin lies within its
// footprint radius (plus 5 mm) of the truth.
std::vector<PartOutcome> Evaluate(const std::vector<SceneModel>& models, const CellSetup& setup,
                                  const std::vector<TruePart>& parts,
                                  const vision::MatchResult& result);

// Reported parts that are confidently wrong (not ambiguous, and of another model or pose than
// the nearest true part, or its COM more than `com_tolerance_mm` from that part's).
int ConfidentWrong(const std::vector<SceneModel>& models, const std::vector<TruePart>& parts,
                   const vision::MatchResult& result, double com_tolerance_mm);

// The COM of the part in the table frame (mm).
Eigen::Vector3d ComOf(const SceneModel& model, const Eigen::Isometry3d& X_TM);

}  // namespace posedb::testing
