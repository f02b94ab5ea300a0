// vision::MatchFrame on realistic perspective cell frames (tests/vision/cell_scenes.h): posedb's
// models, frames from the independent renderer of tests/support/cell_frames.h seen by a
// 1280 x 960 camera 500 mm above the table, tilted 2.5 degrees, with barrel distortion,
// shading, an illumination gradient and noise, and the empty table registered. The floor that
// holds before candidates are verified through the projection (bench/RESULTS.md, "Matching on
// perspective cell frames").
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"
#include "tests/vision/cell_scenes.h"
#include "vision/matcher.h"
#include "vision/opencv_threads.h"
#include "vision/outline.h"

namespace posedb::testing {
namespace {

// Flat parts: poses whose hull is at most this tall (mm).
constexpr double kFlatMm = 12;
// The COM's error bound (mm) for a part of top height h at distance d from the nadir, the
// camera H above the table. Its silhouette is the footprint's and the top's outlines together,
// the top seen d h / (H - h) further out; the matcher scales the centroid towards the nadir as
// if the silhouette were drawn at h / 2, which is right only where the sides show evenly
// around the outline. A concave or lopsided outline (the flat L's inner corner) leaves up to
// half the top's displacement (measured: 0.62 mm for the L 100 mm off the nadir, 0.5 of it);
// the box and the nut, 0.18 to 0.22 mm wherever they lie, set the floor.
double ComToleranceMm(const CellSetup& setup, const SceneModel& model, const TruePart& part) {
  const double H = setup.model.calibration().height_mm;
  const double h = model.height_mm[static_cast<size_t>(part.pose)];
  const double d = (Eigen::Vector2d(part.x_mm, part.y_mm) - setup.model.NadirTable(0, 0)).norm();
  return 0.25 + 0.5 * d * h / (H - h);
}

std::vector<SceneModel> FlatModels() {
  std::vector<SceneModel> models;
  models.push_back(SceneModelOf("box_30x20x10", RenderMesh(Box(30, 20, 10))));
  models.push_back(SceneModelOf("hexnut_24", RenderMesh(HexNut(24, 10, 12))));
  models.push_back(SceneModelOf("lbracket_40x25_flat", RenderMesh(LBracket(40, 25, 4, 6))));
  return models;
}

TEST(MatchSceneTest, FlatPartsInTiltedDistortedFramesAreFoundAndPlaced) {
  const std::vector<SceneModel> models = FlatModels();
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 2.5, -0.15);
  SceneRandom random(15);
  SceneChoice choice;
  choice.max_height_mm = kFlatMm;
  int parts_seen = 0;
  for (int f = 0; f < 6; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const auto parts = IsolatedParts(models, setup, choice, 1 + f % 3, 5, random);
    ASSERT_EQ(parts.size(), static_cast<size_t>(1 + f % 3));
    const SceneLook look = RandomLook(random);
    const CellFrame frame = SceneFrame(models, setup, parts, look, 100 + f);
    const vision::GrayImage table = EmptyTable(setup, look, 200 + f);
    vision::MatchOptions options;
    options.background = table;
    const auto result = vision::MatchFrame(snapshot, setup.model, frame.image, options);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->parts.size(), parts.size());
    const auto outcomes = Evaluate(models, setup, parts, *result);
    for (size_t k = 0; k < parts.size(); ++k) {
      SCOPED_TRACE(models[parts[k].model].name + " pose " + std::to_string(parts[k].pose));
      ASSERT_NE(outcomes[k].match, nullptr) << outcomes[k].unmatched_reason;
      EXPECT_TRUE(outcomes[k].right_model);
      EXPECT_TRUE(outcomes[k].pose_right);
      EXPECT_LT(outcomes[k].com_error_mm, ComToleranceMm(setup, models[parts[k].model], parts[k]));
      ++parts_seen;
    }
  }
  EXPECT_EQ(parts_seen, 12);
}

// Even-odd point-in-polygon test.
bool Inside(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

// The outline a matched part is drawn with (vision/outline.h), through the tilted, distorted
// camera at the answered placement, against the part's true coverage in the frame (the
// independent renderer's mask, its holes filled: the outline is the outer boundary): they
// overlap with an IoU near 1, their boundaries about a pixel apart (the placement is off by
// tenths of a millimetre, 1 to 2 px here).
TEST(MatchSceneTest, MatchedPartsOutlinesCoverTheirTrueSilhouettes) {
  const std::vector<SceneModel> models = FlatModels();
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 2.5, -0.15);
  SceneRandom random(16);
  SceneChoice choice;
  choice.max_height_mm = kFlatMm;
  int parts_seen = 0;
  for (int f = 0; f < 3; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const auto parts = IsolatedParts(models, setup, choice, 1 + f, 5, random);
    const SceneLook look = RandomLook(random);
    const CellFrame frame = SceneFrame(models, setup, parts, look, 300 + f);
    vision::MatchOptions options;
    const vision::GrayImage table = EmptyTable(setup, look, 400 + f);
    options.background = table;
    const auto result = vision::MatchFrame(snapshot, setup.model, frame.image, options);
    ASSERT_TRUE(result.ok()) << result.status();
    for (const vision::PartMatch& part : result->parts) {
      SCOPED_TRACE(part.model_id + " pose " + std::to_string(part.pose_index));
      const vision::PoseTemplate* t = snapshot.models.at(part.model_id)->Pose(part.pose_index);
      ASSERT_NE(t, nullptr);
      const auto outline = vision::ProjectedOutlinePx(
          *t, {{part.x_mm, part.y_mm}, part.theta_deg * M_PI / 180}, setup.model);
      ASSERT_TRUE(outline.ok()) << outline.status();
      ASSERT_GE(outline->size(), 4u);
      EXPECT_LE(outline->size(), 200u);
      // IoU over the part's box and 10 px around it (the parts are isolated); the truth's
      // holes are what the border's flood fill does not reach.
      const auto& [u0, v0, w, h] = part.bbox_px;
      const int left = std::max(0, u0 - 10), top = std::max(0, v0 - 10);
      const int right = std::min(frame.mask.width, u0 + w + 10);
      const int bottom = std::min(frame.mask.height, v0 + h + 10);
      const int rw = right - left, rh = bottom - top;
      std::vector<std::uint8_t> outside(static_cast<size_t>(rw) * rh, 0);
      std::vector<std::pair<int, int>> stack;
      auto visit = [&](int u, int v) {
        if (u < 0 || v < 0 || u >= rw || v >= rh) return;
        std::uint8_t& seen = outside[static_cast<size_t>(v) * rw + u];
        if (seen || frame.mask.at(left + u, top + v) >= 128) return;
        seen = 1;
        stack.emplace_back(u, v);
      };
      for (int u = 0; u < rw; ++u) visit(u, 0), visit(u, rh - 1);
      for (int v = 0; v < rh; ++v) visit(0, v), visit(rw - 1, v);
      while (!stack.empty()) {
        const auto [u, v] = stack.back();
        stack.pop_back();
        visit(u + 1, v), visit(u - 1, v), visit(u, v + 1), visit(u, v - 1);
      }
      int both = 0, either = 0;
      for (int v = top; v < bottom; ++v) {
        for (int u = left; u < right; ++u) {
          const bool truth = !outside[static_cast<size_t>(v - top) * rw + (u - left)];
          const bool drawn = Inside(*outline, {u + 0.5, v + 0.5});
          both += truth && drawn;
          either += truth || drawn;
        }
      }
      ASSERT_GT(either, 1000);
      const double iou = static_cast<double>(both) / either;
      EXPECT_GT(iou, 0.95);
      ++parts_seen;
    }
  }
  EXPECT_EQ(parts_seen, 6);
}

// Two parts whose footprints touch, through the 10 degree camera, with the tall L bracket in
// the database: two boxes standing side by side without a neck between them (a frame of
// bench/match_scene_benchmark), which the bracket fitted at IoU 0.72 and was answered
// confidently, 9 to 13 mm off, before every blob's fit was checked for what it leaves
// unexplained or predicts over the table; and random pairs. Every answer is a right part or
// declared ambiguous; the rest is reported unmatched.
TEST(MatchSceneTest, TouchingPairsAreSplitOrReportedNeverConfidentlyWrong) {
  std::vector<SceneModel> models;
  models.push_back(SceneModelOf("box_30x20x10", RenderMesh(Box(30, 20, 10))));
  models.push_back(SceneModelOf("lbracket_50x30", RenderMesh(LBracket(50, 30, 5, 20))));
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 10, -0.25);
  int standing = -1;  // the box on its 20 x 10 end, 30 mm tall
  for (size_t p = 0; p < models[0].height_mm.size(); ++p) {
    if (std::abs(models[0].height_mm[p] - 30) < 0.01) standing = static_cast<int>(p);
  }
  ASSERT_GE(standing, 0);
  std::vector<std::vector<TruePart>> scenes = {
      {Placed(models, 0, standing, 82.2, -41.4, 111.7 * M_PI / 180),
       Placed(models, 0, standing, 65.6, -27.1, 120.1 * M_PI / 180)}};
  SceneRandom random(17);
  for (int k = 0; k < 2; ++k) scenes.push_back(TouchingPair(models, setup, {}, random));
  for (size_t f = 0; f < scenes.size(); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    ASSERT_EQ(scenes[f].size(), 2u);
    const SceneLook look = RandomLook(random);
    const CellFrame frame = SceneFrame(models, setup, scenes[f], look, 500 + f);
    vision::MatchOptions options;
    const vision::GrayImage table = EmptyTable(setup, look, 600 + f);
    options.background = table;
    const auto result = vision::MatchFrame(snapshot, setup.model, frame.image, options);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(ConfidentWrong(models, scenes[f], *result, 2), 0);
    EXPECT_EQ(result->parts.size() + result->unmatched.size(), result->parts.size() == 2 ? 2u : 1u)
        << "a split pair is two parts, else one unmatched blob";
    std::printf(
        "frame %zu: %zu parts, %zu unmatched%s\n", f, result->parts.size(),
        result->unmatched.size(),
        result->unmatched.empty() ? "" : (" (" + result->unmatched[0].reason + ")").c_str());
  }
}

// Tall parts far off the axis of the 10-degree camera, where the walls decide the pose: each
// was answered in another pose or refused by match_scene_benchmark (stop 19). The screw
// standing on its head, 13 mm tall in the frame's corner, lost to its twin on its tip (inner
// edges outvoted the projection); the printer part's true pose glanced fourth and was not
// refined; the corner bracket's true pose, first by its invariants, was never scanned over
// angles, and its mirror twin's leftover read as a neighbour (bench/RESULTS.md, stop 20).
// `part` alone in a frame of `setup` (its look's noise from `seed`), matched with the empty
// table registered: answered with the right model in its own pose, nothing confidently wrong;
// its COM error into *com_error_mm, and where asked its angle error and the number of answers.
void ExpectAnsweredInItsPose(const std::vector<SceneModel>& models,
                             const vision::IndexSnapshot& snapshot, const CellSetup& setup,
                             const TruePart& part, std::uint32_t seed, double* com_error_mm,
                             double* angle_error_deg = nullptr, size_t* answers = nullptr) {
  const SceneLook look;
  const CellFrame frame = SceneFrame(models, setup, {part}, look, 700 + seed);
  vision::MatchOptions options;
  const vision::GrayImage table = EmptyTable(setup, look, 800 + seed);
  options.background = table;
  const auto result = vision::MatchFrame(snapshot, setup.model, frame.image, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const auto outcomes = Evaluate(models, setup, {part}, *result);
  ASSERT_NE(outcomes[0].match, nullptr) << outcomes[0].unmatched_reason;
  EXPECT_TRUE(outcomes[0].right_model);
  EXPECT_TRUE(outcomes[0].pose_right) << "answered pose " << outcomes[0].match->pose_index;
  EXPECT_EQ(ConfidentWrong(models, {part}, *result, 2), 0);
  *com_error_mm = outcomes[0].com_error_mm;
  if (angle_error_deg != nullptr) *angle_error_deg = outcomes[0].angle_error_deg;
  if (answers != nullptr) *answers = result->parts.size();
}

// The benchmark's models that the tall parts' failures were answered as: a screw, a corner
// bracket and a brace, appended to `models`.
void AddTheLookAlikes(std::vector<SceneModel>* models) {
  models->push_back(SceneModelOf(
      "m3x10_screw", RenderMeshFile(CorpusMesh("debian-prusaslicer-shapes/M3x10_screw.stl"))));
  models->push_back(SceneModelOf(
      "corner_bracket", RenderMeshFile(CorpusMesh("openbuilds-generated/corner_bracket.stl"))));
  models->push_back(SceneModelOf("openbeam_brace", RenderMeshFile(TestDataFile("lbracket.stl"))));
}

TEST(MatchSceneTest, TallPartsFarOffAxisAreAnsweredInTheirOwnPose) {
  vision::RunOpenCvOnCallerThreads();  // as the server runs
  std::vector<SceneModel> models;
  models.push_back(
      SceneModelOf("x_end_idler", RenderMeshFile(CorpusMesh("prusa-i3-mk3s/x-end-idler.stl"))));
  AddTheLookAlikes(&models);  // screw 1, corner bracket 2, brace 3
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 10, -0.25);
  const double deg = M_PI / 180;
  const std::vector<TruePart> parts = {Placed(models, 1, 1, 105.9, 69.7, 12.1 * deg),
                                       Placed(models, 0, 3, 60.1, 1.8, -59.4 * deg),
                                       Placed(models, 2, 2, 89.6, 17.8, 88.8 * deg)};
  for (size_t k = 0; k < parts.size(); ++k) {
    const TruePart& part = parts[k];
    SCOPED_TRACE(models[part.model].name + " pose " + std::to_string(part.pose));
    double com_error_mm = 0;
    ExpectAnsweredInItsPose(models, snapshot, setup, part, static_cast<std::uint32_t>(k),
                            &com_error_mm);
  }
}

// Far off the axis a tall part's walls may outweigh its top in the silhouette, whose moments
// then give its angle 30 degrees off: the box standing on its end in the frame's corner
// glanced 31st and was refused as touching (a corner bracket fitted at IoU 0.80, its leftover
// taken for a neighbour), and the 50 mm tall L bracket was split into itself and a phantom
// screw. Such poses are scanned over their angles (Scorer::WallsDominate).
TEST(MatchSceneTest, TallPartsWhoseWallsOutweighTheirTopAreFoundAtTheirAngle) {
  vision::RunOpenCvOnCallerThreads();
  std::vector<SceneModel> models;
  models.push_back(SceneModelOf("box_30x20x10", RenderMesh(Box(30, 20, 10))));
  models.push_back(SceneModelOf("lbracket_50x30", RenderMesh(LBracket(50, 30, 5, 20))));
  AddTheLookAlikes(&models);
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 10, -0.25);
  const double deg = M_PI / 180;
  const std::vector<TruePart> parts = {Placed(models, 0, 4, 91.5, -75.4, 52.7 * deg),
                                       Placed(models, 1, 4, 54.4, 59.2, 65.8 * deg)};
  for (size_t k = 0; k < parts.size(); ++k) {
    const TruePart& part = parts[k];
    SCOPED_TRACE(models[part.model].name + " pose " + std::to_string(part.pose));
    double com_error_mm = 0, angle_error_deg = 0;
    size_t answers = 0;
    ExpectAnsweredInItsPose(models, snapshot, setup, part, 200 + static_cast<std::uint32_t>(k),
                            &com_error_mm, &angle_error_deg, &answers);
    // 1 mm and 2.5 degrees: where the walls dominate, the angle is what the silhouette
    // pins least (the benchmark's p95 is under 0.5 degrees, its worst about 2).
    EXPECT_LT(com_error_mm, 1.0);
    EXPECT_LT(angle_error_deg, 2.5);
    EXPECT_EQ(answers, 1u) << "an answer that is no part";
  }
}

// The raspberry cover (a 6.5 mm plate with a grille of windows) standing 38 mm tall on its
// edge at the frame's edge, where the camera tilted 10 degrees sees the table through its
// windows (match_scene_benchmark --camera 1, the one part it refused): with one interval a
// column the windows were filled in, the true placement scored IoU 0.69 and the part was
// refused (low_score); with two layers a column it is answered in its pose.
TEST(MatchSceneTest, AStandingWallWithWindowsFarOffAxisIsAnsweredInItsPose) {
  vision::RunOpenCvOnCallerThreads();
  std::vector<SceneModel> models;
  models.push_back(SceneModelOf("raspberry_cover",
                                RenderMeshFile(CorpusMesh("prusa-i3-mk3s/raspberry_cover.stl"))));
  const vision::IndexSnapshot snapshot = SnapshotOf(models);
  const CellSetup setup = CellSetupOf(500, 10, -0.25);
  const TruePart part = Placed(models, 0, 2, 106.3, -9.7, -94.4 * M_PI / 180);
  ASSERT_GT(models[0].height_mm[2], 37);  // on its edge
  double com_error_mm = 0;
  ExpectAnsweredInItsPose(models, snapshot, setup, part, 10, &com_error_mm);
  EXPECT_LT(com_error_mm, ComToleranceMm(setup, models[0], part));
}

}  // namespace
}  // namespace posedb::testing
