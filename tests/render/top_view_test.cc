// Top views measured against geometry: areas, heights, the analytic silhouette of every pose,
// and where the rest-frame origin falls (docs/DESIGN.md section 3).
#include "render/top_view.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <set>
#include <tuple>

#include <gtest/gtest.h>

#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "tests/render/picture_checks.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace posedb::render {
namespace {

namespace shapes = ::posedb::testing;
using testing::AnalyzeShape;
using testing::CountNonZero;
using testing::IoU;

// Renders every pose of `analysis` with `options`; one upload of the mesh.
std::vector<TopView> RenderAll(Renderer& renderer, const geometry::PartAnalysis& analysis,
                               const TopViewOptions& options) {
  const auto infos = PlanTopViews(analysis.hull.vertices, analysis.poses.poses, options);
  EXPECT_TRUE(infos.ok()) << infos.status();
  if (!infos.ok()) return {};
  const auto mesh = renderer.AddMesh(analysis.loaded.mesh, {}, {});
  EXPECT_TRUE(mesh.ok()) << mesh.status();
  if (!mesh.ok()) return {};
  std::vector<TopView> views;
  for (size_t i = 0; i < infos->size(); ++i) {
    auto view = RenderTopView(renderer, *mesh, analysis.poses.poses[i].X_RM, (*infos)[i]);
    EXPECT_TRUE(view.ok()) << view.status();
    if (view.ok()) views.push_back(std::move(*view));
  }
  return views;
}

// Which rest-frame axis the box stands on: its height is the edge along the support normal.
double BoxHeightMm(const Eigen::Vector3d& normal_M) {
  const Eigen::Vector3d n = normal_M.cwiseAbs();
  return n.x() > 0.99 ? 30 : n.y() > 0.99 ? 20 : 10;
}

class BoxTopViewTest : public ::testing::Test {
 protected:
  void SetUp() override {
    analysis_ = AnalyzeShape(shapes::Box(30, 20, 10));
    ASSERT_EQ(analysis_.poses.poses.size(), 6u);
    renderer_ = testing::NewRenderer();
    ASSERT_NE(renderer_, nullptr);
    views_ = RenderAll(*renderer_, analysis_, {.px_per_mm = 10});
    ASSERT_EQ(views_.size(), 6u);
  }
  geometry::PartAnalysis analysis_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<TopView> views_;
};

TEST_F(BoxTopViewTest, MaskAreaIsTheFootprintInEveryPose) {
  // Footprint seen from above: the two edges other than the height, at 10 px/mm.
  const std::map<int, int> expected_px = {{10, 300 * 200}, {20, 300 * 100}, {30, 200 * 100}};
  for (size_t i = 0; i < views_.size(); ++i) {
    const double h = BoxHeightMm(analysis_.poses.poses[i].normal_M);
    const int area = CountNonZero(views_[i].mask);
    EXPECT_NEAR(area, expected_px.at(static_cast<int>(h)),
                0.01 * expected_px.at(static_cast<int>(h)))
        << "pose " << i << " height " << h;
    // The pixel rule makes an axis-aligned rectangle of whole pixels exact.
    EXPECT_EQ(area, expected_px.at(static_cast<int>(h))) << "pose " << i;
  }
}

TEST_F(BoxTopViewTest, TallestPosesReadTheirHeightOnTop) {
  int checked_10mm = 0;
  for (size_t i = 0; i < views_.size(); ++i) {
    const int expected =
        static_cast<int>(std::lround(BoxHeightMm(analysis_.poses.poses[i].normal_M) * 100));
    std::set<int> values;
    for (size_t p = 0; p < views_[i].height.pixels.size(); ++p) {
      if (views_[i].mask.pixels[p] != 0) {
        values.insert(views_[i].height.pixels[p]);
      } else {
        EXPECT_EQ(views_[i].height.pixels[p], 0);
      }
    }
    EXPECT_EQ(values, std::set<int>{expected}) << "pose " << i;
    checked_10mm += expected == 1000;
  }
  EXPECT_EQ(checked_10mm, 2);  // both 10 mm high poses (normal +z and -z) read 10.00 mm
}

TEST_F(BoxTopViewTest, OriginPixelIsWhereTheCentreOfMassProjects) {
  for (size_t i = 0; i < views_.size(); ++i) {
    const TopView& view = views_[i];
    const Eigen::Vector3d com_R = analysis_.poses.poses[i].X_RM * analysis_.mass.center_of_mass_mm;
    const Eigen::Vector2d com_px = PixelOf(view.info, com_R);
    EXPECT_NEAR((com_px - view.info.origin_px).norm(), 0, 1e-6);
    // For a box the COM is above the middle of the footprint: the mask's centroid.
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    for (int v = 0; v < view.mask.height; ++v) {
      for (int u = 0; u < view.mask.width; ++u) {
        if (view.mask.at(u, v) == 0) continue;
        sum += Eigen::Vector2d(u + 0.5, v + 0.5);
        ++n;
      }
    }
    EXPECT_NEAR((sum / n - view.info.origin_px).norm(), 0, 0.5) << "pose " << i;
  }
}

TEST_F(BoxTopViewTest, OneScaleAndSizeForAllPosesWithTheLongEdgeAlongX) {
  for (const TopView& view : views_) {
    EXPECT_EQ(view.info.px_per_mm, 10);
    EXPECT_EQ(view.info.width_px, 300 + 2 * 8);
    EXPECT_EQ(view.info.height_px, 200 + 2 * 8);
  }
  // The canonical frame puts the principal axis along +x: 300 px wide, 200 px tall.
  const TopView& flat = views_[0];
  ASSERT_EQ(BoxHeightMm(analysis_.poses.poses[0].normal_M), 10);
  int columns = 0, rows = 0;
  for (int u = 0; u < flat.mask.width; ++u) columns += flat.mask.at(u, flat.mask.height / 2) != 0;
  for (int v = 0; v < flat.mask.height; ++v) rows += flat.mask.at(flat.mask.width / 2, v) != 0;
  EXPECT_EQ(columns, 300);
  EXPECT_EQ(rows, 200);
}

TEST_F(BoxTopViewTest, ShadedIsNonBlackExactlyOnTheMask) {
  for (const TopView& view : views_) {
    for (size_t p = 0; p < view.mask.pixels.size(); ++p) {
      EXPECT_EQ(view.shaded.pixels[p] != 0, view.mask.pixels[p] != 0);
      EXPECT_TRUE(view.mask.pixels[p] == 0 || view.mask.pixels[p] == 255);
    }
  }
}

class LBracketTopViewTest : public ::testing::Test {
 protected:
  void SetUp() override {
    analysis_ = AnalyzeShape(shapes::LBracket(50, 30, 5, 20));
    ASSERT_GE(analysis_.poses.poses.size(), 4u);
    renderer_ = testing::NewRenderer();
    ASSERT_NE(renderer_, nullptr);
    views_ = RenderAll(*renderer_, analysis_, {.px_per_mm = 10});
    ASSERT_EQ(views_.size(), analysis_.poses.poses.size());
  }
  geometry::PartAnalysis analysis_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<TopView> views_;
};

// The mask equals the analytic projection (computed here from X_RM, px_per_mm and origin_px
// alone): any mirroring, rotation or offset in the renderer would break it.
TEST_F(LBracketTopViewTest, MaskIsTheAnalyticProjectionInEveryPose) {
  const auto& poses = analysis_.poses.poses;
  for (size_t i = 0; i < views_.size(); ++i) {
    SCOPED_TRACE("pose " + std::to_string(i));
    const GrayImage silhouette =
        testing::ProjectedSilhouette(analysis_.loaded.mesh, poses[i].X_RM, views_[i].info);
    const GrayImage hull =
        testing::ProjectedConvexHull(analysis_.hull.vertices, poses[i].X_RM, views_[i].info);
    const double iou_mesh = IoU(views_[i].mask, silhouette);
    const double iou_hull = IoU(views_[i].mask, hull);
    std::printf("pose %zu normal (%.2f %.2f %.2f): IoU mesh %.5f hull %.5f mirrored %.3f\n", i,
                poses[i].normal_M.x(), poses[i].normal_M.y(), poses[i].normal_M.z(), iou_mesh,
                iou_hull, IoU(testing::Mirrored(views_[i].mask), silhouette));
    EXPECT_GT(iou_mesh, 0.999);
    // Lying on an end face (normal along x) the L profile itself shows: its concave corner
    // covers 375 of the hull's 937.5 mm^2. In every other pose the silhouette is convex.
    if (std::abs(poses[i].normal_M.x()) > 0.99) {
      EXPECT_NEAR(iou_hull, 375 / 937.5, 0.01);
      EXPECT_NEAR(CountNonZero(views_[i].mask), 375 * 100, 0.01 * 375 * 100);
      // The profile is asymmetric, so a mirrored picture would not match.
      EXPECT_LT(IoU(testing::Mirrored(views_[i].mask), silhouette), 0.9);
    } else {
      EXPECT_GT(iou_hull, 0.99);
    }
  }
}

TEST_F(LBracketTopViewTest, HeightsAreTheAnalyticTopSurface) {
  for (size_t i = 0; i < views_.size(); ++i) {
    const HeightImage expected = testing::ProjectedHeights(
        analysis_.loaded.mesh, analysis_.poses.poses[i].X_RM, views_[i].info);
    int covered = 0, exact = 0;
    for (size_t p = 0; p < expected.pixels.size(); ++p) {
      if (views_[i].mask.pixels[p] == 0 || expected.pixels[p] == 0) continue;
      ++covered;
      exact += std::abs(views_[i].height.pixels[p] - expected.pixels[p]) <= 1;
    }
    ASSERT_GT(covered, 1000);
    // Only pixel centres on a step's edge may see the lower side of the step.
    EXPECT_GT(exact, 0.995 * covered) << "pose " << i;
  }
}

// A box stands on the table with its whole underside: the view from below sees the table plane
// (0) wherever the view from above sees the box.
TEST_F(BoxTopViewTest, UndersideIsOnTheTableInEveryPose) {
  for (size_t i = 0; i < views_.size(); ++i) {
    int covered = 0, on_table = 0;
    for (size_t p = 0; p < views_[i].mask.pixels.size(); ++p) {
      if (!views_[i].mask.pixels[p]) {
        EXPECT_EQ(views_[i].bottom.pixels[p], 0);
        continue;
      }
      ++covered;
      on_table += views_[i].bottom.pixels[p] <= 1;
    }
    ASSERT_GT(covered, 10'000);
    EXPECT_EQ(on_table, covered) << "pose " << i;
  }
}

// Every pose of every closed corpus part up to 6,000 triangles, at the default size: no pixel
// reads above the part's top (its highest vertex in the pose, X_RM * p_M) or above the surface
// around it (the CPU's ProjectedHeights over its 3 x 3 pixel centres), and the highest pixel
// is the highest point of the surface over any pixel centre, which is the top itself wherever
// a face or an edge at the top covers a centre. Before exact depth (render/gl_renderer.cc),
// walls seen edge-on read up to the depth range's end, mm above the part (issue 18). 0.02 mm:
// the heights' 0.01 mm rounding and float depth over the range. Against the pixels around,
// 0.05 mm: a centre on an edge that the CPU's own rounding misses takes its neighbours', one
// pixel away on a slope.
TEST(TopViewCorpusTest, HeightsStayWithinThePartInEveryPose) {
  constexpr int kSpikeTol = 5;  // 0.01 mm units
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  int parts = 0, poses = 0, at_top = 0;
  std::set<std::tuple<int, int, double>> seen;  // one of the copies of a part in other formats
  for (const auto& row : posedb::testing::ReadManifest()) {
    if (row.closed != "yes" || row.oriented != "yes" || row.status != "OK" ||
        row.triangles > 6000 || row.assimp != "ok" ||
        !seen.insert({row.vertices, row.triangles, row.volume}).second) {
      continue;
    }
    SCOPED_TRACE(row.path);
    auto loaded = geometry::ReadMeshFile(posedb::testing::TestDataFile(row.path), {});
    if (!loaded.ok()) continue;  // the loader tests say which files load
    auto analysis = geometry::AnalyzePart(std::move(*loaded), geometry::PartOptions{});
    if (!analysis.ok()) continue;
    ++parts;
    const std::vector<TopView> views = RenderAll(*renderer, *analysis, {});
    ASSERT_EQ(views.size(), analysis->poses.poses.size());
    for (size_t i = 0; i < views.size(); ++i) {
      const Eigen::Isometry3d& X_RM = analysis->poses.poses[i].X_RM;
      double top_mm = -INFINITY;
      for (const Eigen::Vector3d& p_M : analysis->loaded.mesh.vertices) {
        top_mm = std::max(top_mm, (X_RM * p_M).z());
      }
      const HeightImage expected =
          testing::ProjectedHeights(analysis->loaded.mesh, X_RM, views[i].info);
      const HeightImage& h = views[i].height;
      int highest = 0, expected_highest = 0, spikes = 0;
      for (int v = 0; v < h.height; ++v) {
        for (int u = 0; u < h.width; ++u) {
          expected_highest = std::max<int>(expected_highest, expected.at(u, v));
          if (!views[i].mask.at(u, v)) continue;
          highest = std::max<int>(highest, h.at(u, v));
          int around = 0;
          for (int dv = -1; dv <= 1; ++dv) {
            for (int du = -1; du <= 1; ++du) {
              around = std::max<int>(around, expected.at(std::clamp(u + du, 0, h.width - 1),
                                                         std::clamp(v + dv, 0, h.height - 1)));
            }
          }
          spikes += h.at(u, v) > around + kSpikeTol;
        }
      }
      ++poses;
      at_top += std::abs(0.01 * highest - top_mm) <= 0.02;
      EXPECT_LE(0.01 * highest, top_mm + 0.02) << "pose " << i << " of " << views.size();
      EXPECT_LE(0.01 * expected_highest, top_mm + 0.005) << "pose " << i;
      EXPECT_NEAR(highest, expected_highest, 2) << "pose " << i << " top " << top_mm;
      EXPECT_EQ(spikes, 0) << "pose " << i;
    }
  }
  std::printf("%d parts, %d poses, %d with a pixel at the top\n", parts, poses, at_top);
  EXPECT_GT(parts, 30);
}

// A cylinder lying on a side of its 64-gon: seen from below, its underside rises from the line
// it rests on to the axis' height at its edges, b(d) = a - sqrt(r^2 - d^2) at distance d from
// the axis (a: the apothem), and seen from above its top falls as a + sqrt(r^2 - d^2). Within
// 0.8 r of the axis the polygon is within 0.02 mm of the circle there.
TEST(TopViewUndersideTest, LyingCylinderUndersideIsTheAnalyticCircle) {
  constexpr double r = 10, length = 30;
  constexpr int segments = 64;
  const geometry::PartAnalysis a = AnalyzeShape(shapes::Cylinder(r, length, segments));
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const std::vector<TopView> views = RenderAll(*renderer, a, {.px_per_mm = 10});
  ASSERT_EQ(views.size(), a.poses.poses.size());
  const double apothem = r * std::cos(std::numbers::pi / segments);
  int lying = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    const Eigen::Isometry3d& X_RM = a.poses.poses[i].X_RM;
    const Eigen::Vector3d axis = X_RM.linear() * Eigen::Vector3d::UnitZ();
    if (std::abs(axis.z()) > 1e-6) continue;  // standing on an end
    ++lying;
    const Eigen::Vector2d p0 = X_RM.translation().head<2>();
    const Eigen::Vector2d u = axis.head<2>().normalized();
    const TopView& v = views[i];
    int checked = 0, bottom_ok = 0, top_ok = 0;
    for (int j = 0; j < v.info.height_px; ++j) {
      for (int k = 0; k < v.info.width_px; ++k) {
        const size_t p = static_cast<size_t>(j) * v.info.width_px + k;
        if (!v.mask.pixels[p]) continue;
        const Eigen::Vector2d q((k + 0.5 - v.info.origin_px.x()) / v.info.px_per_mm,
                                (v.info.origin_px.y() - (j + 0.5)) / v.info.px_per_mm);
        const double along = (q - p0).dot(u);
        const double d = std::abs(u.x() * (q - p0).y() - u.y() * (q - p0).x());
        if (along < 1 || along > length - 1 || d > 0.8 * r) continue;
        ++checked;
        const double rise = std::sqrt(r * r - d * d);
        bottom_ok += std::abs(0.01 * v.bottom.pixels[p] - (apothem - rise)) <= 0.05;
        top_ok += std::abs(0.01 * v.height.pixels[p] - (apothem + rise)) <= 0.05;
      }
    }
    ASSERT_GT(checked, 20'000) << "pose " << i;
    EXPECT_EQ(bottom_ok, checked) << "pose " << i;
    EXPECT_EQ(top_ok, checked) << "pose " << i;
  }
  EXPECT_GT(lying, 0);
}

TEST(TopViewPlanTest, SizeGivenFitsTheLargestPoseInsideTheMargins) {
  const geometry::PartAnalysis a = AnalyzeShape(shapes::Box(30, 20, 10));
  const auto infos = PlanTopViews(a.hull.vertices, a.poses.poses,
                                  {.width_px = 400, .height_px = 300, .margin_px = 8});
  ASSERT_TRUE(infos.ok()) << infos.status();
  for (const RenderInfo& info : *infos) {
    EXPECT_EQ(info.width_px, 400);
    EXPECT_EQ(info.height_px, 300);
    // 30 mm along x into 384 px limits the scale (20 mm into 284 px would allow more).
    EXPECT_DOUBLE_EQ(info.px_per_mm, 384.0 / 30);
  }
}

TEST(TopViewPlanTest, NeitherScaleNorSizeMakesTheLongerSideFitPx) {
  const geometry::PartAnalysis a = AnalyzeShape(shapes::Box(30, 20, 10));
  const auto infos = PlanTopViews(a.hull.vertices, a.poses.poses, {.fit_px = 256});
  ASSERT_TRUE(infos.ok()) << infos.status();
  EXPECT_EQ((*infos)[0].width_px, 256);
  EXPECT_EQ((*infos)[0].height_px, 8 + 160 + 8);
  EXPECT_DOUBLE_EQ((*infos)[0].px_per_mm, 240.0 / 30);
}

TEST(TopViewPlanTest, BadOptionsAreRefusedWithTheirReason) {
  const geometry::PartAnalysis a = AnalyzeShape(shapes::Box(30, 20, 10));
  const auto& hull = a.hull.vertices;
  const auto& poses = a.poses.poses;
  const auto reason = [&](const TopViewOptions& o) {
    const auto r = PlanTopViews(hull, poses, o);
    EXPECT_FALSE(r.ok());
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), core::StatusCode::kInvalidArgument);
    }
    return r.ok() ? std::string("ok") : r.status().reason();
  };
  EXPECT_EQ(reason({.px_per_mm = -1}), "bad_scale");
  EXPECT_EQ(reason({.px_per_mm = NAN}), "bad_scale");
  EXPECT_EQ(reason({.width_px = 100}), "bad_size");
  EXPECT_EQ(reason({.width_px = 10, .height_px = 10, .margin_px = 8}), "bad_size");
  EXPECT_EQ(reason({.px_per_mm = 1000}), "bad_size");  // 30,000 px wide
  EXPECT_EQ(reason({.px_per_mm = 10, .width_px = 200, .height_px = 200}), "does_not_fit");
  const auto empty = PlanTopViews(hull, {}, {});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().reason(), "no_poses");
}

TEST(TopViewCameraTest, MapsRestPointsToTheirDocumentedPixels) {
  RenderInfo info{.width_px = 200, .height_px = 100, .px_per_mm = 4, .origin_px = {60.25, 70.5}};
  const Camera camera = TopViewCamera(info, -1, 9);
  const Eigen::Vector3d p_R(5, 3, 4);
  const Eigen::Vector4d clip = camera.clip_from_world * p_R.homogeneous();
  const double u = (clip.x() / clip.w() + 1) / 2 * info.width_px;
  const double v = (1 - clip.y() / clip.w()) / 2 * info.height_px;
  EXPECT_NEAR(u, 60.25 + 5 * 4, 1e-12);
  EXPECT_NEAR(v, 70.5 - 3 * 4, 1e-12);
  EXPECT_NEAR((clip.z() / clip.w() + 1) / 2, (9 - 4) / 10.0, 1e-12);  // depth 0 at the top
}

// A square tube: outer x in [-a, a], z in [0, height], a hole x in (-b, b), z in (z0, z1)
// straight through it along y, from y = 0 to `length`. Each face's triangles are wound by its
// outward normal.
geometry::TriangleMesh SquareTube(double a, double height, double b, double z0, double z1,
                                  double length) {
  using V = Eigen::Vector3d;
  geometry::TriangleMesh mesh;
  auto quad = [&](V p0, V p1, V p2, V p3, const V& outward) {
    if ((p1 - p0).cross(p2 - p0).dot(outward) < 0) std::swap(p1, p3);
    const int n = static_cast<int>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {p0, p1, p2, p3});
    mesh.triangles.push_back({n, n + 1, n + 2});
    mesh.triangles.push_back({n, n + 2, n + 3});
  };
  // A face along the tube through the section's points (x, z) p and q.
  auto side = [&](Eigen::Vector2d p, Eigen::Vector2d q, const V& outward) {
    quad(V(p.x(), 0, p.y()), V(q.x(), 0, q.y()), V(q.x(), length, q.y()), V(p.x(), length, p.y()),
         outward);
  };
  side({-a, 0}, {a, 0}, -V::UnitZ());
  side({a, 0}, {a, height}, V::UnitX());
  side({a, height}, {-a, height}, V::UnitZ());
  side({-a, height}, {-a, 0}, -V::UnitX());
  side({-b, z0}, {b, z0}, V::UnitZ());  // the hole's faces look into it
  side({b, z0}, {b, z1}, -V::UnitX());
  side({b, z1}, {-b, z1}, -V::UnitZ());
  side({-b, z1}, {-b, z0}, V::UnitX());
  // The two ends: the ring between the outer and the hole's rectangles, in four trapezoids.
  const Eigen::Vector2d outer[4] = {{-a, 0}, {a, 0}, {a, height}, {-a, height}};
  const Eigen::Vector2d inner[4] = {{-b, z0}, {b, z0}, {b, z1}, {-b, z1}};
  for (const double y : {0.0, length}) {
    const V outward = V(0, y == 0 ? -1 : 1, 0);
    for (int k = 0; k < 4; ++k) {
      const int m = (k + 1) % 4;
      quad(V(outer[k].x(), y, outer[k].y()), V(outer[m].x(), y, outer[m].y()),
           V(inner[m].x(), y, inner[m].y()), V(inner[k].x(), y, inner[k].y()), outward);
    }
  }
  return mesh;
}

int GapPixels(const TopView& v) {
  return static_cast<int>(std::count_if(v.gap_low.pixels.begin(), v.gap_low.pixels.end(),
                                        [](std::uint16_t g) { return g != 0; }));
}

// Every pose of `analysis` drawn as RenderPart draws it: with the columns' gaps.
std::vector<TopView> RenderAllWithGaps(Renderer& renderer, const geometry::PartAnalysis& analysis,
                                       const TopViewOptions& options) {
  std::vector<TopView> views = RenderAll(renderer, analysis, options);
  for (size_t i = 0; i < views.size(); ++i) {
    AddColumnGaps(analysis.loaded.mesh, analysis.poses.poses[i].X_RM, &views[i]);
  }
  return views;
}

// The rest-frame point at pixel (u, v)'s centre, at height z.
Eigen::Vector3d RestPointAt(const RenderInfo& info, int u, int v, double z_mm) {
  return {(u + 0.5 - info.origin_px.x()) / info.px_per_mm,
          (info.origin_px.y() - (v + 0.5)) / info.px_per_mm, z_mm};
}

// The tube lying with its hole horizontal: a column through the hole has the hole as its gap,
// within a render pixel's worth of height; one beside it (a render pixel clear) has none. On
// its end the hole is vertical and no column has a gap.
TEST(TopViewGapsTest, ATubeLyingOnItsSideHasItsHoleAsTheGap) {
  constexpr double a = 10, height = 16, b = 5, z0 = 4, z1 = 12, length = 30;
  const geometry::PartAnalysis tube = AnalyzeShape(SquareTube(a, height, b, z0, z1, length));
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const std::vector<TopView> views = RenderAllWithGaps(*renderer, tube, {.px_per_mm = 8});
  ASSERT_EQ(views.size(), tube.poses.poses.size());
  const Eigen::AlignedBox3d hole_M(Eigen::Vector3d(-b, 0, z0), Eigen::Vector3d(b, length, z1));
  int lying = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    SCOPED_TRACE("pose " + std::to_string(i));
    const Eigen::Isometry3d& X_RM = tube.poses.poses[i].X_RM;
    const TopView& v = views[i];
    const double px_mm = 1 / v.info.px_per_mm;
    const Eigen::Vector3d along_R = X_RM.linear() * Eigen::Vector3d::UnitY();
    if (std::abs(along_R.z()) > 0.99) {  // on an end
      EXPECT_EQ(GapPixels(v), 0);
      continue;
    }
    ++lying;
    // The hole in the rest frame: its height range, and which columns pass through it.
    Eigen::AlignedBox3d hole_R;
    for (int k = 0; k < 8; ++k)
      hole_R.extend(X_RM * hole_M.corner(Eigen::AlignedBox3d::CornerType(k)));
    const Eigen::AlignedBox3d inner_M(hole_M.min() + Eigen::Vector3d::Constant(px_mm),
                                      hole_M.max() - Eigen::Vector3d::Constant(px_mm));
    const Eigen::AlignedBox3d outer_M(hole_M.min() - Eigen::Vector3d::Constant(px_mm),
                                      hole_M.max() + Eigen::Vector3d::Constant(px_mm));
    int through = 0, gap_right = 0, beside = 0, gap_beside = 0;
    for (int row = 0; row < v.info.height_px; ++row) {
      for (int col = 0; col < v.info.width_px; ++col) {
        if (!v.mask.at(col, row)) continue;
        const Eigen::Vector3d mid_M =
            X_RM.inverse() * RestPointAt(v.info, col, row, hole_R.center().z());
        const int low = v.gap_low.at(col, row), high = v.gap_high.at(col, row);
        if (inner_M.contains(mid_M)) {
          ++through;
          gap_right += std::abs(0.01 * low - hole_R.min().z()) <= px_mm &&
                       std::abs(0.01 * high - hole_R.max().z()) <= px_mm;
        } else if (!outer_M.contains(mid_M)) {
          ++beside;
          gap_beside += low != 0 || high != 0;
        }
      }
    }
    // The hole's cross-section seen from above: its volume over its height in the pose.
    const Eigen::Vector3d inner = inner_M.sizes();
    const double inner_height = (X_RM.linear().row(2).transpose().cwiseAbs()).dot(inner);
    const double s = v.info.px_per_mm;
    EXPECT_GT(through, 0.95 * inner.prod() / inner_height * s * s);
    EXPECT_EQ(gap_right, through);
    EXPECT_GT(beside, 1000);
    EXPECT_EQ(gap_beside, 0);
  }
  EXPECT_GE(lying, 2);
}

// Twice the signed solid angle that the mesh subtends at p over 4 pi: its winding number
// about p (1 inside a closed outward mesh, 0 outside), independent of any ray.
double WindingNumber(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_RM,
                     const Eigen::Vector3d& p_R) {
  double sum = 0;
  for (const geometry::Triangle& t : mesh.triangles) {
    const Eigen::Vector3d a = X_RM * mesh.vertices[static_cast<size_t>(t[0])] - p_R;
    const Eigen::Vector3d b = X_RM * mesh.vertices[static_cast<size_t>(t[1])] - p_R;
    const Eigen::Vector3d c = X_RM * mesh.vertices[static_cast<size_t>(t[2])] - p_R;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2 * std::atan2(num, den);
  }
  return sum / (4 * std::numbers::pi);
}

// The Prusa raspberry cover (a 6.5 mm plate with a grille of windows) standing on its edge:
// the camera sees through the windows, and the columns there have gaps. Each gap is empty and
// the material below and above it solid, as the mesh's winding number says at their middles.
TEST(TopViewGapsTest, TheRaspberryCoverOnItsEdgeHasItsWindowsAsGaps) {
  auto loaded =
      geometry::ReadMeshFile(posedb::testing::CorpusMesh("prusa-i3-mk3s/raspberry_cover.stl"), {});
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto analysis = geometry::AnalyzePart(std::move(*loaded), geometry::PartOptions{});
  ASSERT_TRUE(analysis.ok()) << analysis.status();
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const std::vector<TopView> views = RenderAllWithGaps(*renderer, *analysis, {.px_per_mm = 5});
  int standing = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    SCOPED_TRACE("pose " + std::to_string(i));
    const TopView& v = views[i];
    const Eigen::Isometry3d& X_RM = analysis->poses.poses[i].X_RM;
    int highest = 0;
    for (std::uint16_t h : v.height.pixels) highest = std::max<int>(highest, h);
    const int gaps = GapPixels(v);
    if (highest < 3000) {  // lying: the windows are vertical, the columns have none
      EXPECT_LT(gaps, 0.01 * CountNonZero(v.mask));
      continue;
    }
    ++standing;
    EXPECT_GT(gaps, 200);  // 0.04 mm^2 a pixel: several windows' worth
    // Every 7th gap checked: its middle empty, its two layers' middles solid.
    int checked = 0, empty = 0, solid = 0, seen = 0;
    for (int row = 0; row < v.info.height_px; ++row) {
      for (int col = 0; col < v.info.width_px; ++col) {
        const int low = v.gap_low.at(col, row), high = v.gap_high.at(col, row);
        if (low == 0 || seen++ % 7 != 0) continue;
        const int bottom = v.bottom.at(col, row), top = v.height.at(col, row);
        EXPECT_LE(bottom, low);
        EXPECT_LT(low, high);
        EXPECT_LE(high, top);
        auto winding = [&](double z_cmm) {
          return WindingNumber(analysis->loaded.mesh, X_RM,
                               RestPointAt(v.info, col, row, 0.01 * z_cmm));
        };
        ++checked;
        empty += std::abs(winding(0.5 * (low + high))) < 0.1;
        solid += std::abs(winding(0.5 * (bottom + low)) - 1) < 0.1 &&
                 std::abs(winding(0.5 * (high + top)) - 1) < 0.1;
      }
    }
    std::printf(
        "raspberry cover pose %zu: %d of %d pixels with a gap; of %d checked, %d empty "
        "in the gap and %d solid in both layers\n",
        i, gaps, CountNonZero(v.mask), checked, empty, solid);
    ASSERT_GT(checked, 20);
    EXPECT_EQ(empty, checked);
    EXPECT_GE(solid, 0.98 * checked);  // a layer thinner than the codes' rounding may miss
  }
  EXPECT_GT(standing, 0);
}

}  // namespace
}  // namespace posedb::render
