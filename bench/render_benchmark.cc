// Render timings on OSMesa: one pose's top view (shaded, mask and height from one draw) of a
// 50,000-triangle sphere and of the 60,160-triangle hammer scan at 512 px, all poses of the
// hammer, the whole picture set of a part, mesh upload and renderer start-up.
//
// llvmpipe draws on the calling thread alone unless LP_NUM_THREADS says otherwise (main sets
// it to 0 when it is unset), so the figures are for one core.
#include <cstdio>
#include <cstdlib>
#include <memory>

#include <benchmark/benchmark.h>

#include "core/png.h"
#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "render/overview.h"
#include "render/part_renders.h"
#include "render/renderer.h"
#include "render/top_view.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace posedb::render {
namespace {

// One renderer for the benchmark thread, made on first use.
Renderer& TheRenderer() {
  static std::unique_ptr<Renderer> renderer = [] {
    auto made = CreateOsMesaRenderer();
    if (!made.ok()) {
      std::fprintf(stderr, "no renderer: %s\n", made.status().ToString().c_str());
      std::exit(1);
    }
    return std::move(*made);
  }();
  return *renderer;
}

const geometry::PartAnalysis& Hammer() {
  static const geometry::PartAnalysis analysis = [] {
    auto loaded = geometry::ReadMeshFile(testing::CorpusMesh("odedstein-meshes/hammer.obj"), {});
    if (!loaded.ok()) std::exit(1);
    auto analysis = geometry::AnalyzePart(std::move(*loaded), {});
    if (!analysis.ok()) std::exit(1);
    return std::move(*analysis);
  }();
  return analysis;
}

// 2 * 200 * 125 = 50,000 triangles, tilted so no facet is axis-aligned.
struct SphereScene {
  MeshHandle mesh;
  Eigen::Isometry3d X_RM;
  RenderInfo info;
};

const SphereScene& Sphere() {
  static const SphereScene scene = [] {
    SphereScene s;
    const geometry::TriangleMesh sphere = testing::UvSphere(20, 126, 200);
    auto mesh = TheRenderer().AddMesh(sphere, {}, {});
    if (!mesh.ok()) std::exit(1);
    s.mesh = *mesh;
    s.X_RM = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()) *
             Eigen::Translation3d(0, 0, 0);
    s.X_RM.translation().z() = 20;
    s.info = {.width_px = 512, .height_px = 512, .px_per_mm = 12, .origin_px = {256, 256}};
    return s;
  }();
  return scene;
}

void BM_TopViewSphere50kAt512(benchmark::State& state) {
  const SphereScene& s = Sphere();
  for (auto _ : state) {
    auto view = RenderTopView(TheRenderer(), s.mesh, s.X_RM, s.info);
    if (!view.ok()) state.SkipWithError(view.status().ToString().c_str());
    benchmark::DoNotOptimize(view);
  }
}
BENCHMARK(BM_TopViewSphere50kAt512)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_TopViewSphere50kAt512WithPngs(benchmark::State& state) {
  const SphereScene& s = Sphere();
  for (auto _ : state) {
    auto view = RenderTopView(TheRenderer(), s.mesh, s.X_RM, s.info);
    if (!view.ok()) state.SkipWithError(view.status().ToString().c_str());
    benchmark::DoNotOptimize(core::EncodePng(view->shaded));
    benchmark::DoNotOptimize(core::EncodePng(view->mask));
    benchmark::DoNotOptimize(core::EncodePng(view->height));
  }
}
BENCHMARK(BM_TopViewSphere50kAt512WithPngs)->Unit(benchmark::kMillisecond)->UseRealTime();

// The hammer's poses at the default 512 px fit, mesh uploaded once.
struct HammerScene {
  MeshHandle mesh;
  std::vector<RenderInfo> infos;
};

const HammerScene& HammerViews() {
  static const HammerScene scene = [] {
    HammerScene h;
    auto mesh = TheRenderer().AddMesh(Hammer().loaded.mesh, {}, {});
    auto infos = PlanTopViews(Hammer().hull.vertices, Hammer().poses.poses, {});
    if (!mesh.ok() || !infos.ok()) std::exit(1);
    h.mesh = *mesh;
    h.infos = *infos;
    return h;
  }();
  return scene;
}

void BM_TopViewHammerOnePose(benchmark::State& state) {
  const HammerScene& h = HammerViews();
  size_t i = 0;
  for (auto _ : state) {
    const size_t pose = i++ % h.infos.size();
    auto view =
        RenderTopView(TheRenderer(), h.mesh, Hammer().poses.poses[pose].X_RM, h.infos[pose]);
    if (!view.ok()) state.SkipWithError(view.status().ToString().c_str());
    benchmark::DoNotOptimize(view);
  }
  state.counters["triangles"] = static_cast<double>(Hammer().loaded.mesh.triangles.size());
  state.counters["width"] = h.infos[0].width_px;
  state.counters["height"] = h.infos[0].height_px;
}
BENCHMARK(BM_TopViewHammerOnePose)->Unit(benchmark::kMillisecond)->UseRealTime();

// One draw of a hammer pose as a top view draws it, colour only (the plain program) or with
// depth (the exact-depth program: geometry shader, gl_FragDepth; render/gl_renderer.cc), so
// the ratio is what exact depth costs.
void BM_DrawHammerPose(benchmark::State& state, Readback readback) {
  const HammerScene& h = HammerViews();
  const geometry::Pose& pose = Hammer().poses.poses[0];
  const double z = (pose.X_RM * h.mesh.center_M).z();
  Scene scene;
  scene.camera = TopViewCamera(h.infos[0], z - h.mesh.radius_mm - 1, z + h.mesh.radius_mm + 1);
  scene.lighting.lights = {{Eigen::Vector3d::UnitZ(), 0.75}};
  scene.items.push_back({.mesh = h.mesh, .X_WM = pose.X_RM});
  Frame frame;
  for (auto _ : state) {
    const core::Status status = TheRenderer().DrawInto(scene, readback, frame);
    if (!status.ok()) state.SkipWithError(status.ToString().c_str());
    benchmark::DoNotOptimize(frame.color.pixels.data());
  }
}
BENCHMARK_CAPTURE(BM_DrawHammerPose, color, Readback::kColor)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_DrawHammerPose, color_and_depth, Readback::kColorAndDepth)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TopViewHammerAllPoses(benchmark::State& state) {
  const HammerScene& h = HammerViews();
  for (auto _ : state) {
    for (size_t pose = 0; pose < h.infos.size(); ++pose) {
      auto view =
          RenderTopView(TheRenderer(), h.mesh, Hammer().poses.poses[pose].X_RM, h.infos[pose]);
      if (!view.ok()) state.SkipWithError(view.status().ToString().c_str());
      benchmark::DoNotOptimize(view);
    }
  }
  state.counters["poses"] = static_cast<double>(h.infos.size());
}
BENCHMARK(BM_TopViewHammerAllPoses)->Unit(benchmark::kMillisecond)->UseRealTime();

// The overview alone: support colours, upload of the coloured mesh and the hull overlay, two
// 480 px views at 4x multisampling.
void BM_HammerOverview(benchmark::State& state) {
  const geometry::PartAnalysis& a = Hammer();
  for (auto _ : state) {
    const auto colors = SupportFaceColors(a.loaded.mesh, a.hull, a.poses.poses, {});
    auto mesh = TheRenderer().AddMesh(a.loaded.mesh, colors, {});
    if (!mesh.ok()) state.SkipWithError(mesh.status().ToString().c_str());
    auto overview = Overview(TheRenderer(), *mesh, a.hull, a.poses.poses, {});
    benchmark::DoNotOptimize(overview);
    benchmark::DoNotOptimize(TheRenderer().RemoveMesh(*mesh));
  }
}
BENCHMARK(BM_HammerOverview)->Unit(benchmark::kMillisecond)->UseRealTime();

// Everything `posedb render` draws and encodes for the hammer: upload, top views of all poses,
// overview (two 4x multisampled 480 px views), contact sheet, PNGs.
void BM_HammerPartRendersAndPngs(benchmark::State& state) {
  for (auto _ : state) {
    auto renders = RenderPart(TheRenderer(), Hammer(), {});
    if (!renders.ok()) state.SkipWithError(renders.status().ToString().c_str());
    auto pngs = EncodePartRenders(*renders);
    benchmark::DoNotOptimize(pngs);
  }
}
BENCHMARK(BM_HammerPartRendersAndPngs)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_UploadHammer(benchmark::State& state) {
  for (auto _ : state) {
    auto mesh = TheRenderer().AddMesh(Hammer().loaded.mesh, {}, {});
    if (!mesh.ok()) state.SkipWithError(mesh.status().ToString().c_str());
    benchmark::DoNotOptimize(TheRenderer().RemoveMesh(*mesh));
  }
}
BENCHMARK(BM_UploadHammer)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_CreateRenderer(benchmark::State& state) {
  for (auto _ : state) {
    auto renderer = CreateOsMesaRenderer();
    if (!renderer.ok()) state.SkipWithError(renderer.status().ToString().c_str());
    benchmark::DoNotOptimize(renderer);
  }
}
BENCHMARK(BM_CreateRenderer)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace posedb::render

int main(int argc, char** argv) {
  // One core unless the caller asks for llvmpipe's rasterizer threads.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  std::printf("renderer: %s, LP_NUM_THREADS=%s\n",
              posedb::render::TheRenderer().Description().c_str(), std::getenv("LP_NUM_THREADS"));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
