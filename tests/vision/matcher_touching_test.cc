// Matching frames where parts touch: the matcher gets the segmentation's split and reason,
// explains each piece as a part where it can, and never reports a touching pair as one
// confident part.
#include <cmath>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/vision/synthetic.h"
#include "vision/matcher.h"
#include "vision/segment.h"

namespace posedb::vision {
namespace {

using testing::FrameStyle;
using testing::Placement;
using testing::RenderedPart;

constexpr double kDeg = std::numbers::pi / 180;
constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr double kMmPerPx = 0.25;

std::shared_ptr<IndexSnapshot> SnapshotOf(ModelIndex index) {
  auto snapshot = std::make_shared<IndexSnapshot>();
  const std::string id = index.model_id;
  snapshot->models[id] = std::make_shared<const ModelIndex>(std::move(index));
  return snapshot;
}

FrameStyle Realistic() {
  FrameStyle style;
  style.noise_sigma = 3;
  style.blur_sigma_px = 1.0;
  style.gain = 0.9;
  style.ramp = 0.2;
  style.ramp_angle_rad = 0.7;
  return style;
}

// The box's pose lying on its 30 x 20 face.
int FlatPose(const ModelIndex& index) {
  for (size_t i = 0; i < index.poses.size(); ++i) {
    if (std::abs(index.poses[i].area_mm2 - 600) < 6) return static_cast<int>(i);
  }
  return -1;
}

TEST(MatcherTouchingTest, BoxesCornerToCornerAreSplitIntoTheirBoxes) {
  const RenderedPart part = testing::RenderMesh(testing::Box(30, 20, 10));
  const ModelIndex index = testing::IndexOf(part, "m_box");
  const int flat = FlatPose(index);
  ASSERT_GE(flat, 0);
  auto snapshot = SnapshotOf(index);
  const CameraModel camera = testing::ScaleCamera(kMmPerPx, kWidth, kHeight);
  // Corner to corner, overlapping by a 2 x 2 px square.
  const double d = kMmPerPx;
  const std::vector<Placement> pair = {{flat, -15 + d, -10 + d, 0, 1},
                                       {flat, 15 - d, 10 - d, 0, 1}};
  const GrayImage frame =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, pair, Realistic(), 3);
  const GrayImage table =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, {}, Realistic(), 4);
  for (const bool background : {false, true}) {
    SCOPED_TRACE(background ? "with background" : "without background");
    SegmentOptions seg_options;
    if (background) seg_options.background = table;
    const auto seg = Segment(frame, seg_options);
    ASSERT_TRUE(seg.ok()) << seg.status();
    ASSERT_EQ(seg->blobs.size(), 1u);
    EXPECT_EQ(seg->blobs[0].reason, BlobReason::kTouching);
    ASSERT_EQ(seg->blobs[0].pieces.size(), 2u);
    for (const BlobPiece& p : seg->blobs[0].pieces) {
      EXPECT_NEAR(p.area_px, 600 / (kMmPerPx * kMmPerPx), 0.08 * 600 / (kMmPerPx * kMmPerPx));
    }
    MatchOptions options;
    if (background) options.background = table;
    const auto result = MatchFrame(*snapshot, camera, frame, options);
    ASSERT_TRUE(result.ok()) << result.status();
    // Split at the segmentation's neck, never one part: each piece is its box, where it lies
    // (a pixel of the pair's overlap goes to either piece: a quarter pixel on the centroid at
    // most).
    ASSERT_EQ(result->parts.size(), 2u);
    EXPECT_TRUE(result->unmatched.empty());
    for (const Placement& p : pair) {
      const PartMatch* found = nullptr;
      for (const PartMatch& m : result->parts) {
        if (std::hypot(m.x_mm - p.x_mm, m.y_mm - p.y_mm) < 2) found = &m;
      }
      ASSERT_NE(found, nullptr) << "no box at (" << p.x_mm << ", " << p.y_mm << ")";
      EXPECT_EQ(found->pose_index, index.poses[static_cast<size_t>(flat)].pose_index);
      EXPECT_LT(std::hypot(found->x_mm - p.x_mm, found->y_mm - p.y_mm), 0.25 * kMmPerPx);
      EXPECT_LT(std::abs(std::remainder(found->theta_deg * kDeg - p.theta_rad, std::numbers::pi)),
                1 * kDeg);
    }
  }
  // Apart, both are matched.
  const std::vector<Placement> apart = {{flat, -25, 0, 30 * kDeg, 1}, {flat, 25, 0, -30 * kDeg, 1}};
  const GrayImage separate =
      testing::SynthesizeFrame(kWidth, kHeight, camera, part, apart, Realistic(), 5);
  const auto result = MatchFrame(*snapshot, camera, separate, {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->parts.size(), 2u);
  EXPECT_TRUE(result->unmatched.empty());
}

}  // namespace
}  // namespace posedb::vision
