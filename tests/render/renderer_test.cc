// The Renderer contract: errors with their codes, one owning thread, exact coverage.
#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "render/top_view.h"
#include "tests/render/picture_checks.h"
#include "tests/support/shapes.h"

namespace posedb::render {
namespace {

namespace shapes = ::posedb::testing;

Scene TopScene(const MeshHandle& mesh, int width, int height) {
  const RenderInfo info{.width_px = width,
                        .height_px = height,
                        .px_per_mm = 1,
                        .origin_px = {0, static_cast<double>(height)}};
  Scene scene;
  scene.camera = TopViewCamera(info, -10, 10);
  scene.items.push_back({.mesh = mesh});
  return scene;
}

TEST(RendererTest, DescribesItsBackend) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  EXPECT_NE(renderer->Description().find("OSMesa"), std::string::npos) << renderer->Description();
}

TEST(RendererTest, BadMeshesAreRefused) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  geometry::TriangleMesh bad = shapes::Box(1, 1, 1);
  bad.triangles[3][1] = 99;
  for (const auto& result :
       {renderer->AddMesh(geometry::TriangleMesh{}, {}, {}), renderer->AddMesh(bad, {}, {}),
        renderer->AddMesh(shapes::Box(1, 1, 1), std::vector<Rgb>(5), {})}) {
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.status().code(), core::StatusCode::kInvalidArgument);
    EXPECT_EQ(result.status().reason(), "bad_mesh");
  }
}

TEST(RendererTest, BadScenesAreRefused) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const auto mesh = renderer->AddMesh(shapes::Box(4, 4, 4), {}, {});
  ASSERT_TRUE(mesh.ok());
  Scene too_big = TopScene(*mesh, kMaxImageSide + 1, 8);
  EXPECT_EQ(renderer->Draw(too_big, Readback::kColor).status().reason(), "bad_size");
  Scene empty = TopScene(*mesh, 0, 8);
  EXPECT_EQ(renderer->Draw(empty, Readback::kColor).status().reason(), "bad_size");
  Scene multisampled_depth = TopScene(*mesh, 8, 8);
  multisampled_depth.samples = 4;
  EXPECT_EQ(renderer->Draw(multisampled_depth, Readback::kColorAndDepth).status().reason(),
            "bad_scene");
  Scene three_lights = TopScene(*mesh, 8, 8);
  three_lights.lighting.lights.resize(3);
  EXPECT_EQ(renderer->Draw(three_lights, Readback::kColor).status().reason(), "bad_scene");
  ASSERT_TRUE(renderer->RemoveMesh(*mesh).ok());
  const auto gone = renderer->Draw(TopScene(*mesh, 8, 8), Readback::kColor);
  EXPECT_EQ(gone.status().code(), core::StatusCode::kNotFound);
  EXPECT_EQ(renderer->RemoveMesh(*mesh).code(), core::StatusCode::kNotFound);
}

TEST(RendererTest, IsRefusedOnAnotherThread) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  core::Status status;
  std::thread([&] { status = renderer->AddMesh(shapes::Box(1, 1, 1), {}, {}).status(); }).join();
  EXPECT_EQ(status.code(), core::StatusCode::kFailedPrecondition);
  EXPECT_EQ(status.reason(), "wrong_thread");
  EXPECT_TRUE(renderer->AddMesh(shapes::Box(1, 1, 1), {}, {}).ok());
}

// A square from (0,0) to (4,4) mm at 1 px/mm, origin at the bottom-left image corner: exactly
// the 4 x 4 pixels of the image's bottom-left corner, rows counted from the top.
TEST(RendererTest, CoversExactlyThePixelsWhoseCentresAreInside) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const auto mesh = renderer->AddMesh(shapes::Box(4, 4, 1), {}, {});
  ASSERT_TRUE(mesh.ok());
  const auto frame = renderer->Draw(TopScene(*mesh, 8, 6), Readback::kColorAndDepth);
  ASSERT_TRUE(frame.ok()) << frame.status();
  ASSERT_EQ(frame->depth.size(), 48u);
  for (int v = 0; v < 6; ++v) {
    for (int u = 0; u < 8; ++u) {
      const bool inside = u < 4 && v >= 2;
      EXPECT_EQ(frame->depth[v * 8 + u] < 1.0f, inside) << u << "," << v;
      EXPECT_EQ(frame->color.at(u, v, 0) != 0, inside) << u << "," << v;
    }
  }
  // The top face at z = 1 with depth 0 at z = 10 and 1 at z = -10.
  EXPECT_NEAR(frame->depth[5 * 8 + 0], (10 - 1) / 20.0, 1e-6);
}

// Making the second renderer's context current must not make the first draw into it.
TEST(RendererTest, TwoRenderersOnOneThreadKeepTheirOwnMeshes) {
  auto first = testing::NewRenderer();
  ASSERT_NE(first, nullptr);
  const auto small = first->AddMesh(shapes::Box(2, 2, 1), {}, {});
  ASSERT_TRUE(small.ok());
  auto second = testing::NewRenderer();
  ASSERT_NE(second, nullptr);
  const auto large = second->AddMesh(shapes::Box(6, 6, 1), {}, {});
  ASSERT_TRUE(large.ok());
  for (int round = 0; round < 2; ++round) {
    const auto a = first->Draw(TopScene(*small, 8, 8), Readback::kColorAndDepth);
    const auto b = second->Draw(TopScene(*large, 8, 8), Readback::kColorAndDepth);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(std::count_if(a->depth.begin(), a->depth.end(), [](float d) { return d < 1; }), 4);
    EXPECT_EQ(std::count_if(b->depth.begin(), b->depth.end(), [](float d) { return d < 1; }), 36);
  }
  // A handle is only good for the renderer that made it.
  EXPECT_EQ(first->Draw(TopScene(*large, 8, 8), Readback::kColor).status().code(),
            core::StatusCode::kNotFound);
  EXPECT_EQ(second->RemoveMesh(*small).code(), core::StatusCode::kNotFound);
}

TEST(RendererTest, PerTriangleColoursAreDrawn) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const geometry::TriangleMesh box = shapes::Box(4, 4, 1);
  const std::vector<Rgb> colors(box.triangles.size(), Rgb{255, 0, 0});
  const auto mesh = renderer->AddMesh(box, colors, {});
  ASSERT_TRUE(mesh.ok());
  Scene scene = TopScene(*mesh, 8, 6);
  scene.items[0].coloring = Coloring::kPerTriangle;
  scene.lighting.ambient = 1;
  scene.background = {0, 0, 255};
  const auto frame = renderer->Draw(scene, Readback::kColor);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame->color.at(1, 4, 0), 255);
  EXPECT_EQ(frame->color.at(1, 4, 2), 0);
  EXPECT_EQ(frame->color.at(6, 1, 2), 255);  // background
}

// One uniform colour without highlights is lit per vertex (a cheaper shader); per-triangle
// colours and highlights per pixel. Both must give the same picture of a smooth sphere, lit
// from above and from the side, within a grey level or two, with the same coverage; and an
// open surface seen from below is lit on its back face in both.
TEST(RendererTest, PerVertexAndPerPixelLightingAgree) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  const geometry::TriangleMesh sphere = shapes::UvSphere(40, 48, 96);
  const std::vector<Rgb> white(sphere.triangles.size(), Rgb{255, 255, 255});
  const auto mesh = renderer->AddMesh(sphere, white, {});
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  const RenderInfo info{.width_px = 100, .height_px = 100, .px_per_mm = 1, .origin_px = {50, 50}};
  Scene scene;
  scene.camera = TopViewCamera(info, -50, 50);
  scene.lighting.ambient = 0.2;
  scene.lighting.lights = {{Eigen::Vector3d(0, 0, 1), 0.5},
                           {Eigen::Vector3d(1, 0, 1).normalized(), 0.3}};
  scene.items.push_back({.mesh = *mesh});
  const auto per_vertex = renderer->Draw(scene, Readback::kColor);
  scene.items[0].coloring = Coloring::kPerTriangle;
  const auto per_pixel = renderer->Draw(scene, Readback::kColor);
  ASSERT_TRUE(per_vertex.ok() && per_pixel.ok());
  int covered = 0, largest = 0;
  double sum = 0;
  for (int v = 0; v < 100; ++v) {
    for (int u = 0; u < 100; ++u) {
      const int a = per_vertex->color.at(u, v, 0), b = per_pixel->color.at(u, v, 0);
      ASSERT_EQ(a == 0, b == 0) << u << "," << v;
      if (a == 0) continue;
      ++covered;
      largest = std::max(largest, std::abs(a - b));
      sum += std::abs(a - b);
    }
  }
  EXPECT_NEAR(covered, 3.14159 * 40 * 40, 0.02 * 3.14159 * 40 * 40);
  EXPECT_LE(largest, 2);
  EXPECT_LT(sum / covered, 0.5);
  // The centre faces both lights: 255 * (0.2 + 0.5 + 0.3 / sqrt(2)), rounded.
  EXPECT_NEAR(per_vertex->color.at(50, 50, 0), 255 * (0.7 + 0.3 / std::sqrt(2.0)), 1.5);
}

TEST(RendererTest, BackFacesOfOpenSurfacesAreLitInBothShaders) {
  auto renderer = testing::NewRenderer();
  ASSERT_NE(renderer, nullptr);
  // One square facing down (-z): seen from above, only its back face shows.
  geometry::TriangleMesh square;
  square.vertices = {{0, 0, 0}, {4, 0, 0}, {4, 4, 0}, {0, 4, 0}};
  square.triangles = {{0, 2, 1}, {0, 3, 2}};
  const std::vector<Rgb> white(2, Rgb{255, 255, 255});
  const auto mesh = renderer->AddMesh(square, white, {});
  ASSERT_TRUE(mesh.ok());
  Scene scene = TopScene(*mesh, 8, 6);
  scene.lighting.ambient = 0.25;
  scene.lighting.lights = {{Eigen::Vector3d::UnitZ(), 0.5}};
  for (Coloring coloring : {Coloring::kUniform, Coloring::kPerTriangle}) {
    scene.items[0].coloring = coloring;
    const auto frame = renderer->Draw(scene, Readback::kColor);
    ASSERT_TRUE(frame.ok());
    EXPECT_NEAR(frame->color.at(1, 4, 0), 255 * 0.75, 1) << static_cast<int>(coloring);
  }
}

}  // namespace
}  // namespace posedb::render
