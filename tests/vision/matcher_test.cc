// Matching synthetic frames made from real renders: which pose, where, at what angle.
#include "vision/matcher.h"

#include <cmath>
#include <memory>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/vision/synthetic.h"

namespace posedb::vision {
namespace {

using testing::FrameStyle;
using testing::Placement;
using testing::RenderedPart;

constexpr double kDeg = std::numbers::pi / 180;

double AngleErrorDeg(double a_deg, double b_deg, int order) {
  const double period = order == 0 ? 360.0 : 360.0 / order;
  double d = std::fmod(a_deg - b_deg, period);
  if (d < -period / 2) d += period;
  if (d > period / 2) d -= period;
  return std::abs(d);
}

std::shared_ptr<IndexSnapshot> SnapshotOf(ModelIndex index) {
  auto snapshot = std::make_shared<IndexSnapshot>();
  const std::string id = index.model_id;
  snapshot->models[id] = std::make_shared<const ModelIndex>(std::move(index));
  return snapshot;
}

struct Truth {
  int pose_index;
  Placement placement;
};

// Matches `frames` random placements of every pose; returns the worst errors.
struct Errors {
  double position_mm = 0;
  double angle_deg = 0;
  int wrong_pose = 0;
  int missed = 0;
  int ambiguous = 0;
  int frames = 0;
};

class MatcherTest : public ::testing::Test {
 protected:
  static constexpr int kWidth = 640;
  static constexpr int kHeight = 480;
  static constexpr double kMmPerPx = 0.25;

  // Matches `per_pose` random placements of each pose in `poses` (all when empty).
  PartMatch last;  // the last match of Run

  Errors Run(const RenderedPart& part, const std::shared_ptr<IndexSnapshot>& snapshot, int per_pose,
             std::uint32_t seed, FrameStyle style = {}, std::vector<int> poses = {}) {
    const CameraModel camera = testing::ScaleCamera(kMmPerPx, kWidth, kHeight);
    if (poses.empty()) {
      for (size_t p = 0; p < part.pose_renders.size(); ++p) poses.push_back(static_cast<int>(p));
    }
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> pos(-20, 20);
    std::uniform_real_distribution<double> angle(-180, 180);
    Errors e;
    for (const int p : poses) {
      for (int n = 0; n < per_pose; ++n) {
        Placement placement{p, pos(rng), pos(rng), angle(rng) * kDeg, 1};
        const GrayImage frame =
            testing::SynthesizeFrame(kWidth, kHeight, camera, part, {placement}, style, rng());
        auto result = MatchFrame(*snapshot, camera, frame, {});
        ++e.frames;
        if (!result.ok() || result->parts.size() != 1) {
          ++e.missed;
          ADD_FAILURE() << "pose " << p << " frame " << n << ": "
                        << (result.ok()
                                ? std::to_string(result->parts.size()) + " parts, " +
                                      std::to_string(result->unmatched.size()) + " unmatched"
                                : result.status().ToString());
          continue;
        }
        const PartMatch& m = result->parts[0];
        const int truth = part.pose_renders[static_cast<size_t>(p)].pose_index;
        if (m.ambiguous) ++e.ambiguous;
        last = m;
        // The reported placement or one of its alternatives must be the truth.
        struct Option {
          int pose;
          double x, y, theta;
          int order;
        };
        std::vector<Option> options = {
            {m.pose_index, m.x_mm, m.y_mm, m.theta_deg, m.symmetry_order}};
        for (const PoseAlternative& a : m.alternatives) {
          options.push_back({a.pose_index, a.x_mm, a.y_mm, a.theta_deg, m.symmetry_order});
        }
        const Option* chosen = nullptr;
        for (const Option& o : options) {
          if (o.pose != truth) continue;
          if (!chosen || std::hypot(o.x - placement.x_mm, o.y - placement.y_mm) <
                             std::hypot(chosen->x - placement.x_mm, chosen->y - placement.y_mm)) {
            chosen = &o;
          }
        }
        if (chosen == nullptr) {
          ++e.wrong_pose;
          ADD_FAILURE() << "pose " << truth << " matched as " << m.pose_index << " score "
                        << m.score;
          continue;
        }
        e.position_mm = std::max(
            e.position_mm, std::hypot(chosen->x - placement.x_mm, chosen->y - placement.y_mm));
        e.angle_deg = std::max(
            e.angle_deg, AngleErrorDeg(chosen->theta, placement.theta_rad / kDeg, chosen->order));
      }
    }
    return e;
  }
};

// Pose positions in RenderedPart::pose_renders whose silhouette area is near `area_mm2`.
std::vector<int> PosesOfArea(const RenderedPart& part, const ModelIndex& index, double area_mm2) {
  std::vector<int> out;
  for (size_t i = 0; i < index.poses.size(); ++i) {
    if (std::abs(index.poses[i].area_mm2 - area_mm2) < 0.01 * area_mm2) {
      out.push_back(static_cast<int>(i));
    }
  }
  (void)part;
  return out;
}

FrameStyle Realistic() {
  FrameStyle style;
  style.noise_sigma = 2;
  style.blur_sigma_px = 0.9;
  style.gain = 0.9;
  style.offset = 8;
  style.ramp = 0.2;
  style.ramp_angle_rad = 0.7;
  return style;
}

TEST_F(MatcherTest, LBracketMirrorImagePosesAreNeverConfused) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  ASSERT_FALSE(part.pose_renders.empty());
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  const std::vector<int> flat = PosesOfArea(part, index, 375);  // either L-shaped end down
  ASSERT_EQ(flat.size(), 2u);
  auto snapshot = SnapshotOf(index);
  const Errors e = Run(part, snapshot, 10, 1, Realistic(), flat);
  EXPECT_EQ(e.missed, 0);
  EXPECT_EQ(e.wrong_pose, 0);
  EXPECT_EQ(e.ambiguous, 0) << "mirror images are distinguishable from above";
  EXPECT_GT(last.margin, 0.3);
  EXPECT_GT(last.score, 0.9);
  EXPECT_LT(e.position_mm, 0.1 * kMmPerPx);  // 0.1 px
  EXPECT_LT(e.angle_deg, 0.05);
}

TEST_F(MatcherTest, LBracketEveryPoseIsFoundAtItsPlace) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const Errors e = Run(part, snapshot, 4, 2, Realistic());
  EXPECT_EQ(e.missed, 0);
  EXPECT_EQ(e.wrong_pose, 0);
  EXPECT_LT(e.position_mm, 0.1 * kMmPerPx);
  EXPECT_LT(e.angle_deg, 0.05);
  // On its back, its front or its slanted face the silhouette is a rectangle: which end the
  // tall leg is at does not show, so those placements come with their alternative.
  int placement_ambiguous = 0;
  for (const PoseTemplate& t : index.poses) {
    if (t.silhouette_order == 2 && t.symmetry_order == 1) ++placement_ambiguous;
  }
  EXPECT_EQ(e.ambiguous, 4 * placement_ambiguous);
}

TEST_F(MatcherTest, BoxTopAndBottomAreReportedAmbiguous) {
  const RenderedPart part = testing::RenderMesh(testing::Box(30, 20, 10));
  const ModelIndex index = testing::IndexOf(part, "m_box");
  auto snapshot = SnapshotOf(index);
  const Errors e = Run(part, snapshot, 3, 3, Realistic());
  EXPECT_EQ(e.missed, 0);
  EXPECT_EQ(e.wrong_pose, 0);
  EXPECT_EQ(e.ambiguous, e.frames) << "every box face has an identical opposite face";
  EXPECT_LT(e.position_mm, 0.1 * kMmPerPx);
  EXPECT_LT(e.angle_deg, 0.05);
  ASSERT_EQ(last.ambiguous_with.size(), 1u);
  EXPECT_EQ(last.margin, 0);
  EXPECT_EQ(last.symmetry_order, 2);
  EXPECT_LE(std::abs(last.theta_deg), 90.0);
}

TEST_F(MatcherTest, HexNutAngleIsModuloSixtyDegrees) {
  const RenderedPart part = testing::RenderMesh(testing::HexNut(24, 10, 12));
  const ModelIndex index = testing::IndexOf(part, "m_nut");
  std::vector<int> flats;
  for (size_t i = 0; i < index.poses.size(); ++i) {
    if (index.poses[i].silhouette_order == 6) flats.push_back(static_cast<int>(i));
  }
  ASSERT_EQ(flats.size(), 2u);
  auto snapshot = SnapshotOf(index);
  const Errors e = Run(part, snapshot, 6, 4, Realistic(), flats);
  EXPECT_EQ(e.missed, 0);
  EXPECT_EQ(e.wrong_pose, 0);
  EXPECT_LT(e.position_mm, 0.1 * kMmPerPx);
  EXPECT_LT(e.angle_deg, 0.05);
  EXPECT_EQ(last.symmetry_order, 6);
  EXPECT_GT(last.theta_deg, -30.0);
  EXPECT_LE(last.theta_deg, 30.0);
}

TEST_F(MatcherTest, EightSeparatedPartsInOne1080pFrameAreAllFound) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  const CameraModel camera = testing::ScaleCamera(0.2, 1920, 1080);
  std::vector<Placement> placements;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-5, 5);
  std::uniform_real_distribution<double> angle(-180, 180);
  for (int k = 0; k < 8; ++k) {
    const double x = -135 + 90 * (k % 4) + jitter(rng);
    const double y = k < 4 ? 50 + jitter(rng) : -50 + jitter(rng);
    placements.push_back({flat[static_cast<size_t>(k % 2)], x, y, angle(rng) * kDeg, 1});
  }
  const GrayImage frame =
      testing::SynthesizeFrame(1920, 1080, camera, part, placements, Realistic(), 9);
  const auto result = MatchFrame(*snapshot, camera, frame, {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->parts.size(), 8u);
  EXPECT_TRUE(result->unmatched.empty());
  for (const Placement& p : placements) {
    const PartMatch* found = nullptr;
    for (const PartMatch& m : result->parts) {
      if (std::hypot(m.x_mm - p.x_mm, m.y_mm - p.y_mm) < 1) found = &m;
    }
    ASSERT_NE(found, nullptr) << p.x_mm << ", " << p.y_mm;
    EXPECT_EQ(found->pose_index, index.poses[static_cast<size_t>(p.pose)].pose_index);
    EXPECT_LT(std::hypot(found->x_mm - p.x_mm, found->y_mm - p.y_mm), 0.1 * 0.2);
    EXPECT_LT(AngleErrorDeg(found->theta_deg, p.theta_rad / kDeg, 1), 0.05);
  }
}

TEST_F(MatcherTest, LightOnDarkAndDarkOnLightAreBothDetected) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  FrameStyle light = Realistic();
  light.polarity = Polarity::kLightOnDark;
  light.table_level = 35;
  light.part_level = 210;
  const Errors e = Run(part, snapshot, 4, 6, light, flat);
  EXPECT_EQ(e.missed, 0);
  EXPECT_EQ(e.wrong_pose, 0);
  EXPECT_LT(e.position_mm, 0.1 * kMmPerPx);
  const CameraModel camera = testing::ScaleCamera(kMmPerPx, kWidth, kHeight);
  const GrayImage frame =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, {{flat[0], 3, -4, 0.3, 1}}, light, 1);
  const auto result = MatchFrame(*snapshot, camera, frame, {});
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->polarity, Polarity::kLightOnDark);
  MatchOptions forced;
  forced.polarity = Polarity::kDarkOnLight;  // the wrong way round: the table is the "part"
  const auto wrong = MatchFrame(*snapshot, camera, frame, forced);
  ASSERT_TRUE(wrong.ok());
  EXPECT_TRUE(wrong->parts.empty());
}

TEST_F(MatcherTest, BackgroundFrameSeparatesPartsFromAPatternedTable) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  const CameraModel camera = testing::ScaleCamera(kMmPerPx, kWidth, kHeight);
  // A table with dark stripes, between the part and the table in brightness.
  FrameStyle style;
  style.noise_sigma = 1;
  GrayImage table = testing::SynthesizeFrame(kWidth, kHeight, camera, part, {}, style, 1);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      if ((u / 40) % 4 == 0) table.at(u, v) = static_cast<std::uint8_t>(table.at(u, v) * 0.6);
    }
  }
  GrayImage frame = table;
  const GrayImage part_only = testing::SynthesizeFrame(kWidth, kHeight, camera, part,
                                                       {{flat[1], -12, 6, 1.1, 1}}, style, 2);
  // Compose: the part darkens the table by its coverage.
  const GrayImage empty = testing::SynthesizeFrame(kWidth, kHeight, camera, part, {}, style, 2);
  for (size_t i = 0; i < frame.pixels.size(); ++i) {
    const double cover = (empty.pixels[i] - part_only.pixels[i]) / 140.0;
    frame.pixels[i] = static_cast<std::uint8_t>(
        std::clamp(table.pixels[i] * (1 - cover) + 40 * cover, 0.0, 255.0));
  }
  MatchOptions options;
  options.background = table;
  options.polarity = Polarity::kDarkOnLight;
  const auto result = MatchFrame(*snapshot, camera, frame, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->parts.size(), 1u);
  EXPECT_EQ(result->parts[0].pose_index, index.poses[static_cast<size_t>(flat[1])].pose_index);
  EXPECT_LT(std::hypot(result->parts[0].x_mm + 12, result->parts[0].y_mm - 6), 0.05);
}

TEST_F(MatcherTest, RotatedPerspectiveCameraIsRectified) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  CameraCalibration c;
  c.mapping = TableMapping::kHomography;
  const double m = 0.25;
  const double co = std::cos(25 * kDeg);
  const double si = std::sin(25 * kDeg);
  c.H_TP << m * co, m * si, -m * co * 320 - m * si * 240, m * si, -m * co,
      -m * si * 320 + m * co * 240, 1e-5, 2e-5, 1;
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  const Placement placement{flat[0], 8, -6, 40 * kDeg, 1};
  const GrayImage frame =
      testing::SynthesizeFrame(kWidth, kHeight, *camera, part, {placement}, Realistic(), 4);
  const auto result = MatchFrame(*snapshot, *camera, frame, {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->parts.size(), 1u);
  const PartMatch& p = result->parts[0];
  EXPECT_EQ(p.pose_index, index.poses[static_cast<size_t>(flat[0])].pose_index);
  EXPECT_LT(std::hypot(p.x_mm - 8, p.y_mm + 6), 0.05);
  EXPECT_LT(AngleErrorDeg(p.theta_deg, 40, 1), 0.1);
}

TEST_F(MatcherTest, WorldTransformComposesTableCameraAndPose) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  CameraCalibration c;
  c.mm_per_px = kMmPerPx;
  c.origin_px = {kWidth / 2.0, kHeight / 2.0};
  c.X_WT = Eigen::Translation3d(500, -200, 30) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ());
  const auto camera = CameraModel::Create(c);
  const Placement placement{flat[0], 10, 5, 30 * kDeg, 1};
  const GrayImage frame =
      testing::SynthesizeFrame(kWidth, kHeight, *camera, part, {placement}, {}, 4);
  const auto result = MatchFrame(*snapshot, *camera, frame, {});
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->parts.size(), 1u);
  const PartMatch& p = result->parts[0];
  const Eigen::Isometry3d expected = c.X_WT * Eigen::Translation3d(10, 5, 0) *
                                     Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitZ()) *
                                     index.poses[static_cast<size_t>(flat[0])].X_RM;
  EXPECT_LT((p.T_world - expected.matrix()).cwiseAbs().maxCoeff(), 0.05);
}

TEST_F(MatcherTest, CameraHeightCorrectsParallax) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const std::vector<int> flat = PosesOfArea(part, index, 375);
  const PoseTemplate& t = index.poses[static_cast<size_t>(flat[0])];
  CameraCalibration c;
  c.mm_per_px = kMmPerPx;
  c.origin_px = {kWidth / 2.0, kHeight / 2.0};
  c.height_mm = 600;
  const auto camera = CameraModel::Create(c);
  // Drawn as a camera 600 mm up sees it: magnified about the nadir (the frame centre) by
  // H / (H - z) at the silhouette's mean height z = top / 2.
  const double z = 0.5 * t.top_height_mm;
  const double k = 600 / (600 - z);
  const Placement placement{flat[0], 40 * k, -25 * k, 0.4, k};
  const GrayImage frame =
      testing::SynthesizeFrame(kWidth, kHeight, *camera, part, {placement}, {}, 4);
  const auto result = MatchFrame(*snapshot, *camera, frame, {});
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->parts.size(), 1u);
  EXPECT_LT(std::hypot(result->parts[0].x_mm - 40, result->parts[0].y_mm + 25), 0.05);
  EXPECT_NEAR(result->parts[0].scale, k, 1e-3);
}

TEST_F(MatcherTest, EmptyTablesBorderPartsAndUnknownModels) {
  const RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_bracket");
  auto snapshot = SnapshotOf(index);
  const CameraModel camera = testing::ScaleCamera(kMmPerPx, kWidth, kHeight);
  const GrayImage empty =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, {}, Realistic(), 1);
  const auto nothing = MatchFrame(*snapshot, camera, empty, {});
  ASSERT_TRUE(nothing.ok());
  EXPECT_TRUE(nothing->parts.empty());
  EXPECT_TRUE(nothing->unmatched.empty());
  // Half outside the frame: reported, not matched.
  const GrayImage cut =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, {{0, 78, 0, 0.2, 1}}, Realistic(), 1);
  const auto border = MatchFrame(*snapshot, camera, cut, {});
  ASSERT_TRUE(border.ok());
  EXPECT_TRUE(border->parts.empty());
  ASSERT_EQ(border->unmatched.size(), 1u);
  EXPECT_EQ(border->unmatched[0].reason, "touches_border");
  MatchOptions unknown;
  unknown.model_ids = {"m_nope"};
  EXPECT_EQ(MatchFrame(*snapshot, camera, empty, unknown).status().code(),
            core::StatusCode::kNotFound);
  // max_parts limits the answer.
  const GrayImage two = testing::SynthesizeFrame(
      kWidth, kHeight, camera, part, {{0, -35, 0, 0.2, 1}, {0, 35, 0, 1.2, 1}}, Realistic(), 1);
  MatchOptions one;
  one.max_parts = 1;
  const auto limited = MatchFrame(*snapshot, camera, two, one);
  ASSERT_TRUE(limited.ok());
  EXPECT_EQ(limited->parts.size(), 1u);
  EXPECT_EQ(MatchFrame(*snapshot, camera, two, {})->parts.size(), 2u);
}

}  // namespace
}  // namespace posedb::vision
