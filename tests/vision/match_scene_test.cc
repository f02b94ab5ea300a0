// vision::MatchFrame on realistic perspective cell frames (tests/vision/cell_scenes.h): posedb's
// models, frames from the independent renderer of tests/support/cell_frames.h seen by a
// 1280 x 960 camera 500 mm above the table, tilted 2.5 degrees, with barrel distortion,
// shading, an illumination gradient and noise, and the empty table registered. The floor that
// holds before candidates are verified through the projection (bench/RESULTS.md, "Matching on
// perspective cell frames").
#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/vision/cell_scenes.h"
#include "vision/matcher.h"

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

}  // namespace
}  // namespace posedb::testing
