// Pictures for people: support-face colours, the overview and the contact sheet.
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "render/contact_sheet.h"
#include "render/overview.h"
#include "render/part_renders.h"
#include "tests/render/picture_checks.h"
#include "tests/support/shapes.h"

namespace posedb::render {
namespace {

namespace shapes = ::posedb::testing;

TEST(SupportFaceColorsTest, EveryBoxFaceTakesItsPoseColour) {
  const geometry::PartAnalysis a = testing::AnalyzeShape(shapes::Box(30, 20, 10));
  const std::vector<Rgb> colors =
      SupportFaceColors(a.loaded.mesh, a.hull, a.poses.poses, OverviewOptions{});
  ASSERT_EQ(colors.size(), 12u);
  for (const geometry::Pose& pose : a.poses.poses) {
    int count = 0;
    for (size_t t = 0; t < colors.size(); ++t) {
      const auto& tri = a.loaded.mesh.triangles[t];
      const auto& v = a.loaded.mesh.vertices;
      const Eigen::Vector3d n = (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]).normalized();
      const bool on_face = n.dot(pose.normal_M) > 0.999;
      EXPECT_EQ(colors[t] == PoseColor(pose.index), on_face) << "pose " << pose.index;
      count += on_face;
    }
    EXPECT_EQ(count, 2);  // two triangles per box face
  }
}

TEST(SupportFaceColorsTest, LBracketsSlantedHullFaceColoursNoMeshTriangle) {
  const geometry::PartAnalysis a = testing::AnalyzeShape(shapes::LBracket(50, 30, 5, 20));
  const std::vector<Rgb> colors =
      SupportFaceColors(a.loaded.mesh, a.hull, a.poses.poses, OverviewOptions{});
  for (const geometry::Pose& pose : a.poses.poses) {
    const bool slanted = std::abs(pose.normal_M.y()) > 0.1 && std::abs(pose.normal_M.z()) > 0.1;
    const auto n = std::count(colors.begin(), colors.end(), PoseColor(pose.index));
    // A face that bridges the concave corner touches the mesh only along two edges.
    if (slanted) {
      EXPECT_EQ(n, 0) << "pose " << pose.index;
    } else {
      EXPECT_GT(n, 0) << "pose " << pose.index;
    }
  }
}

TEST(OverviewTest, ShowsThePartTwiceWithItsPoseColours) {
  const geometry::PartAnalysis a = testing::AnalyzeShape(shapes::Box(30, 20, 10));
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const auto renders = RenderPart(*renderer, a, {});
  ASSERT_TRUE(renders.ok()) << renders.status();
  const RgbImage& overview = renders->overview;
  EXPECT_EQ(overview.width, 2 * OverviewOptions{}.view_px);
  EXPECT_GT(overview.height, OverviewOptions{}.view_px);
  // Each view shows three faces of the box, so three pose colours per half, six in all. A lit
  // face is its pose colour times a brightness: the same direction in RGB space.
  const int view_px = OverviewOptions{}.view_px;
  std::set<int> hues_left, hues_right;
  for (int v = 0; v < view_px + 30; ++v) {
    for (int u = 0; u < overview.width; ++u) {
      const Eigen::Vector3d c(overview.at(u, v, 0), overview.at(u, v, 1), overview.at(u, v, 2));
      if (c.maxCoeff() - c.minCoeff() < 40) continue;  // gray part, background, text
      for (const geometry::Pose& pose : a.poses.poses) {
        const Rgb p = PoseColor(pose.index);
        if (c.normalized().dot(Eigen::Vector3d(p.r, p.g, p.b).normalized()) > 0.998) {
          (u < view_px ? hues_left : hues_right).insert(pose.index);
        }
      }
    }
  }
  EXPECT_EQ(hues_left.size(), 3u);
  EXPECT_EQ(hues_right.size(), 3u);
  std::set<int> all = hues_left;
  all.insert(hues_right.begin(), hues_right.end());
  EXPECT_EQ(all.size(), 6u);
}

// Thumbnails keep their black background, so each is one large black region of the same size.
TEST(ContactSheetTest, HasOneThumbnailPerPoseAtOneScale) {
  const geometry::PartAnalysis a = testing::AnalyzeShape(shapes::Box(30, 20, 10));
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  PartRenderOptions options;
  options.top_view.px_per_mm = 4;      // 136 x 96 px pictures
  options.contact_sheet.cell_px = 68;  // shrunk by one half
  const auto renders = RenderPart(*renderer, a, options);
  ASSERT_TRUE(renders.ok()) << renders.status();
  const RgbImage& sheet = renders->contact_sheet;
  cv::Mat black(sheet.height, sheet.width, CV_8U);
  for (int v = 0; v < sheet.height; ++v) {
    for (int u = 0; u < sheet.width; ++u) {
      black.at<uint8_t>(v, u) =
          sheet.at(u, v, 0) == 0 && sheet.at(u, v, 1) == 0 && sheet.at(u, v, 2) == 0 ? 255 : 0;
    }
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(black, labels, stats, centroids, 4);
  int thumbnails = 0;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) < 300) continue;
    ++thumbnails;
    EXPECT_NEAR(stats.at<int>(i, cv::CC_STAT_WIDTH), 68, 1);
    EXPECT_NEAR(stats.at<int>(i, cv::CC_STAT_HEIGHT), 48, 1);
  }
  EXPECT_EQ(thumbnails, 6);
  EXPECT_EQ(ContactSheet({}, {}, {}).status().reason(), "no_poses");
}

// Drawing polls before each picture (six top views, the overview, the contact sheet) and
// encoding before each pose's PNGs; the first true stops with kCancelled.
TEST(PartRendersTest, StopWhenCancelledSaysSo) {
  const geometry::PartAnalysis a = testing::AnalyzeShape(shapes::Box(30, 20, 10));
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  PartRenderOptions options;
  int polls = 0;
  options.cancelled = [&] { return ++polls >= 2; };
  const auto stopped = RenderPart(*renderer, a, options);
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), core::StatusCode::kCancelled);
  EXPECT_EQ(polls, 2);

  polls = 0;
  options.cancelled = [&] { return ++polls < 0; };
  const auto drawn = RenderPart(*renderer, a, options);
  ASSERT_TRUE(drawn.ok()) << drawn.status();
  EXPECT_EQ(polls, 8);
  EXPECT_EQ(drawn->poses.size(), 6u);
  int encode_polls = 0;
  const auto pngs = EncodePartRenders(*drawn, [&] { return ++encode_polls >= 3; });
  ASSERT_FALSE(pngs.ok());
  EXPECT_EQ(pngs.status().code(), core::StatusCode::kCancelled);
  EXPECT_EQ(encode_polls, 3);
}

}  // namespace
}  // namespace posedb::render
