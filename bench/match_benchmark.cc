// match_benchmark: accuracy and latency of vision::MatchFrame on synthetic camera frames made
// from the OSMesa renders of real parts, with exact ground truth (bench/RESULTS.md, section
// "Matching").
//
// Each frame: random part, pose, position and angle; gain, offset, noise, blur, an illumination
// ramp, a scale error of up to +-0.5 % (the part drawn larger or smaller about its rest origin)
// and either polarity. Scenarios: 640 x 480 with one part, 1920 x 1080 with one part and with
// eight separated parts. Latency is in-process, single-threaded, warm (each frame matched once
// before it is timed).
//
// usage: match_benchmark [--frames N] [--seed S]
//        match_benchmark --write-frame FILE.png   (a 640 x 480 frame of tests/data/lbracket.stl
//                                                  at 0.25 mm/px, for bench/match_load.sh)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/png.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"
#include "tests/vision/synthetic.h"
#include "vision/frame_io.h"
#include "vision/matcher.h"

namespace {

using namespace posedb;  // NOLINT: a benchmark's main file
using testing::FrameStyle;
using testing::Placement;
using testing::RenderedPart;

constexpr double kDeg = std::numbers::pi / 180;

struct Part {
  std::string name;
  RenderedPart rendered;
  vision::ModelIndex index;
  double radius_mm = 0;  // of the largest pose's footprint about the rest origin
};

struct Stats {
  std::vector<double> latency_ms;
  std::vector<double> position_px;
  std::vector<double> angle_deg;
  int parts = 0;                // ground-truth parts
  int found = 0;                // matched to a reported part
  int distinct = 0;             // whose silhouette no other pose (of any part) shares
  int distinct_right = 0;       // ... reported as that pose, with no other pose offered
  int lookalike = 0;            // whose silhouette another pose shares at this resolution
  int lookalike_flagged = 0;    // ... reported ambiguous, the truth among the options
  int lookalike_resolved = 0;   // ... decided by inner edges, rightly
  int wrong = 0;                // a pose reported that is not the truth, the truth not offered
  int pose_ambiguous = 0;       // answers offering other poses
  int placement_ambiguous = 0;  // answers offering other placements of the same pose only
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1);
  return v[k];
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / v.size());
}

double AngleErrorDeg(double a, double b, int order) {
  const double period = order == 0 ? 360.0 : 360.0 / order;
  return std::abs(std::remainder(a - b, period));
}

FrameStyle RandomStyle(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  FrameStyle s;
  const bool light = u(rng) < 0.5;
  s.polarity = light ? vision::Polarity::kLightOnDark : vision::Polarity::kDarkOnLight;
  s.table_level = light ? 30 + 20 * u(rng) : 180 + 40 * u(rng);
  s.part_level = light ? 190 + 40 * u(rng) : 40 + 30 * u(rng);
  s.shading = 0.25;
  s.gain = 0.8 + 0.4 * u(rng);
  s.offset = -10 + 20 * u(rng);
  s.noise_sigma = 1 + 2 * u(rng);
  s.blur_sigma_px = 0.6 + 0.6 * u(rng);
  s.ramp = 0.3 * u(rng);
  s.ramp_angle_rad = 2 * std::numbers::pi * u(rng);
  s.supersample = 8;
  return s;
}

// Every part's poses in one index (pose i of part k is k * 100 + i): which poses of any part
// share a silhouette.
struct Lookalikes {
  vision::ModelIndex all;
  bool Any(size_t part, int pose, double resolution_mm) const {
    return !all.TwinsOf(static_cast<int>(part) * 100 + pose, resolution_mm).empty();
  }
};

void Evaluate(const std::vector<Part>& parts, const vision::IndexSnapshot& snapshot,
              const Lookalikes& lookalikes, const vision::CameraModel& camera, int width,
              int height, int per_frame, int frames, std::uint32_t seed, Stats* stats) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double mm_per_px = camera.calibration().mm_per_px;
  const double half_w = width * mm_per_px / 2;
  const double half_h = height * mm_per_px / 2;
  for (int f = 0; f < frames; ++f) {
    struct Truth {
      const Part* part;
      size_t part_index;
      Placement placement;
    };
    std::vector<Truth> truths;
    std::vector<testing::PlacedPart> placed;
    const int cols = per_frame == 1 ? 1 : 4;
    const int rows = per_frame == 1 ? 1 : 2;
    for (int k = 0; k < per_frame; ++k) {
      const size_t part_index = rng() % parts.size();
      const Part& part = parts[part_index];
      Placement p;
      p.pose = static_cast<int>(rng() % part.rendered.pose_renders.size());
      const double cell_w = 2 * half_w / cols;
      const double cell_h = 2 * half_h / rows;
      const double cx = -half_w + cell_w * (k % cols + 0.5);
      const double cy = half_h - cell_h * (k / cols + 0.5);
      const double room_x = std::max(0.0, cell_w / 2 - part.radius_mm - 4);
      const double room_y = std::max(0.0, cell_h / 2 - part.radius_mm - 4);
      p.x_mm = cx + (2 * u(rng) - 1) * room_x;
      p.y_mm = cy + (2 * u(rng) - 1) * room_y;
      p.theta_rad = (360 * u(rng) - 180) * kDeg;
      p.scale = 1 + 0.01 * (u(rng) - 0.5);
      truths.push_back({&part, part_index, p});
      placed.push_back({&part.rendered, p});
    }
    const FrameStyle style = RandomStyle(rng);
    const vision::GrayImage frame =
        testing::SynthesizeScene(width, height, camera, placed, style, rng());
    vision::MatchOptions options;
    (void)vision::MatchFrame(snapshot, camera, frame, options);  // warm
    const auto start = std::chrono::steady_clock::now();
    const auto result = vision::MatchFrame(snapshot, camera, frame, options);
    stats->latency_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    if (!result.ok()) {
      std::fprintf(stderr, "frame %d: %s\n", f, result.status().ToString().c_str());
      stats->parts += per_frame;
      continue;
    }
    for (const Truth& t : truths) {
      ++stats->parts;
      const vision::PoseTemplate& truth_pose =
          t.part->index.poses[static_cast<size_t>(t.placement.pose)];
      const vision::PartMatch* m = nullptr;
      double best = 1e9;
      for (const vision::PartMatch& candidate : result->parts) {
        double d = std::hypot(candidate.x_mm - t.placement.x_mm, candidate.y_mm - t.placement.y_mm);
        for (const auto& a : candidate.alternatives) {
          d = std::min(d, std::hypot(a.x_mm - t.placement.x_mm, a.y_mm - t.placement.y_mm));
        }
        if (d < best) {
          best = d;
          m = &candidate;
        }
      }
      if (m == nullptr || best > 10) continue;
      ++stats->found;
      const bool lookalike = lookalikes.Any(t.part_index, truth_pose.pose_index, 1.5 * mm_per_px);
      // The reported placement and its alternatives; the truth's pose nearest the truth.
      struct Option {
        std::string model;
        int pose;
        double x, y, theta;
      };
      std::vector<Option> options_seen = {
          {m->model_id, m->pose_index, m->x_mm, m->y_mm, m->theta_deg}};
      bool other_poses = false;
      for (const auto& a : m->alternatives) {
        options_seen.push_back({a.model_id, a.pose_index, a.x_mm, a.y_mm, a.theta_deg});
        other_poses = other_poses || a.model_id != m->model_id || a.pose_index != m->pose_index;
      }
      if (other_poses) ++stats->pose_ambiguous;
      if (m->ambiguous && !other_poses) ++stats->placement_ambiguous;
      const Option* right = nullptr;
      for (const Option& o : options_seen) {
        if (o.model != t.part->index.model_id || o.pose != truth_pose.pose_index) continue;
        if (!right || std::hypot(o.x - t.placement.x_mm, o.y - t.placement.y_mm) <
                          std::hypot(right->x - t.placement.x_mm, right->y - t.placement.y_mm)) {
          right = &o;
        }
      }
      const bool reported_right =
          m->model_id == t.part->index.model_id && m->pose_index == truth_pose.pose_index;
      if (std::getenv("MATCH_BENCH_DEBUG") &&
          (lookalike ? !other_poses && !reported_right : other_poses || !reported_right)) {
        std::fprintf(stderr,
                     "%s truth pose %d (look-alike %d) -> %s pose %d, %zu alternatives, "
                     "score %.3f\n",
                     t.part->name.c_str(), truth_pose.pose_index, lookalike, m->model_id.c_str(),
                     m->pose_index, m->alternatives.size(), m->score);
      }
      if (right == nullptr) ++stats->wrong;
      if (lookalike) {
        ++stats->lookalike;
        if (other_poses && right != nullptr) ++stats->lookalike_flagged;
        if (!other_poses && reported_right) ++stats->lookalike_resolved;
      } else {
        ++stats->distinct;
        if (reported_right && !other_poses) ++stats->distinct_right;
      }
      if (right == nullptr) continue;
      stats->position_px.push_back(
          std::hypot(right->x - t.placement.x_mm, right->y - t.placement.y_mm) / mm_per_px);
      stats->angle_deg.push_back(
          AngleErrorDeg(right->theta, t.placement.theta_rad / kDeg, truth_pose.symmetry_order));
    }
  }
}

void Report(const char* name, const Stats& s) {
  std::printf(
      "| %s | %d | %d | %.2f %% (%d) | %d / %d + %d | %d | %.1f %% | %.1f %% | %.4f | "
      "%.4f | %.4f | %.4f | %.2f | %.2f |\n",
      name, s.parts, s.found, s.distinct ? 100.0 * s.distinct_right / s.distinct : 100.0,
      s.distinct, s.lookalike_flagged, s.lookalike, s.lookalike_resolved, s.wrong,
      s.parts ? 100.0 * s.pose_ambiguous / s.parts : 0.0,
      s.parts ? 100.0 * s.placement_ambiguous / s.parts : 0.0, Rms(s.position_px),
      Percentile(s.position_px, 0.99), Rms(s.angle_deg), Percentile(s.angle_deg, 0.99),
      Percentile(s.latency_ms, 0.5), Percentile(s.latency_ms, 0.99));
  std::fflush(stdout);
}

Part MakePart(const std::string& name, RenderedPart rendered) {
  Part p;
  p.name = name;
  p.rendered = std::move(rendered);
  auto index = vision::BuildModelIndex("m_" + name, "bench", p.rendered.pose_renders);
  if (!index.ok()) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), index.status().ToString().c_str());
    std::exit(1);
  }
  p.index = std::move(*index);
  const vision::CameraModel unit = testing::ScaleCamera(1.0, 0, 0);
  for (size_t k = 0; k < p.rendered.pose_renders.size(); ++k) {
    const Eigen::AlignedBox2d box =
        testing::FootprintPx(unit, p.rendered, {static_cast<int>(k), 0, 0, 0, 1});
    // With a 1 mm/px camera centred at 0, pixels are mm (y flipped): the farthest corner.
    for (int c = 0; c < 4; ++c) {
      p.radius_mm =
          std::max(p.radius_mm, box.corner(static_cast<Eigen::AlignedBox2d::CornerType>(c)).norm());
    }
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 1000;
  std::uint32_t seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames") frames = std::atoi(argv[i + 1]);
    if (flag == "--seed") seed = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    if (flag == "--write-frame") {
      // The part as the server renders it, lying in pose 1, camera origin at the frame centre.
      const RenderedPart part = testing::RenderMeshFile(testing::TestDataFile("lbracket.stl"));
      const auto camera = testing::ScaleCamera(0.25, 640, 480);
      std::mt19937 rng(seed);
      FrameStyle style = RandomStyle(rng);
      const vision::GrayImage frame =
          testing::SynthesizeFrame(640, 480, camera, part, {{1, 5, -3, 20 * kDeg, 1}}, style, 1);
      const std::string png = *core::EncodePng(frame);
      std::FILE* f = std::fopen(argv[i + 1], "wb");
      if (f == nullptr || std::fwrite(png.data(), 1, png.size(), f) != png.size()) return 1;
      std::fclose(f);
      return 0;
    }
  }
  std::vector<Part> parts;
  parts.push_back(
      MakePart("lbracket_50x30", testing::RenderMesh(testing::LBracket(50, 30, 5, 20))));
  parts.push_back(MakePart("hexnut_24", testing::RenderMesh(testing::HexNut(24, 10, 12))));
  parts.push_back(MakePart("box_30x20x10", testing::RenderMesh(testing::Box(30, 20, 10))));
  parts.push_back(MakePart("openbeam_lbracket",
                           testing::RenderMeshFile(testing::TestDataFile("lbracket.stl"))));
  parts.push_back(MakePart("x_end_idler", testing::RenderMeshFile(testing::CorpusMesh(
                                              "prusa-i3-mk3s/x-end-idler.stl"))));
  vision::IndexSnapshot snapshot;
  std::printf("parts:\n");
  for (Part& p : parts) {
    int twins = 0;
    for (const auto& t : p.index.poses) twins += !p.index.TwinsOf(t.pose_index, 0.3).empty();
    std::printf(
        "  %-18s %zu poses (%d with a silhouette twin), radius %.1f mm, render %.2f px/mm\n",
        p.name.c_str(), p.index.poses.size(), twins, p.radius_mm,
        p.index.poses.empty() ? 0 : p.index.poses[0].px_per_mm);
    snapshot.models[p.index.model_id] = std::make_shared<const vision::ModelIndex>(p.index);
  }
  Lookalikes lookalikes;
  {
    std::vector<vision::PoseRenders> all;
    for (size_t k = 0; k < parts.size(); ++k) {
      for (vision::PoseRenders r : parts[k].rendered.pose_renders) {
        r.pose_index += static_cast<int>(k) * 100;
        all.push_back(std::move(r));
      }
    }
    lookalikes.all = *vision::BuildModelIndex("all", "", all);
    for (const auto& pair : lookalikes.all.pairs) {
      if (pair.a / 100 != pair.b / 100 && pair.difference_mm < 0.5) {
        std::printf("  look-alikes across parts: %s pose %d and %s pose %d (differ by %.2f mm)\n",
                    parts[static_cast<size_t>(pair.a / 100)].name.c_str(), pair.a % 100,
                    parts[static_cast<size_t>(pair.b / 100)].name.c_str(), pair.b % 100,
                    pair.difference_mm);
      }
    }
  }
  std::printf(
      "\n| scenario | parts | found | pose accuracy, distinct silhouettes (n) | "
      "look-alikes flagged / n + resolved | wrong | other poses offered | other "
      "placements offered | pos RMS px | pos p99 px | angle RMS deg | angle p99 deg | "
      "p50 ms | p99 ms |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
      "| ---: | ---: | ---: | ---: | ---: |\n");
  {
    Stats s;
    const auto camera = testing::ScaleCamera(0.25, 640, 480);
    Evaluate(parts, snapshot, lookalikes, camera, 640, 480, 1, frames, seed, &s);
    Report("640x480, 1 part, 0.25 mm/px", s);
  }
  {
    Stats s;
    const auto camera = testing::ScaleCamera(0.2, 1920, 1080);
    Evaluate(parts, snapshot, lookalikes, camera, 1920, 1080, 1, std::max(50, frames / 5), seed + 1,
             &s);
    Report("1920x1080, 1 part, 0.2 mm/px", s);
  }
  {
    Stats s;
    const auto camera = testing::ScaleCamera(0.2, 1920, 1080);
    Evaluate(parts, snapshot, lookalikes, camera, 1920, 1080, 8, std::max(25, frames / 10),
             seed + 2, &s);
    Report("1920x1080, 8 parts, 0.2 mm/px", s);
  }
  // Decoding, for the server's total: one PNG and one JPEG frame of each size.
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1920, 1080}}) {
    std::mt19937 rng(seed);
    const auto camera = testing::ScaleCamera(0.2, w, h);
    const vision::GrayImage frame = testing::SynthesizeFrame(
        w, h, camera, parts[0].rendered, {{0, 0, 0, 0.3, 1}}, RandomStyle(rng), 1);
    const std::string png = *core::EncodePng(frame);
    std::vector<double> ms;
    for (int k = 0; k < 50; ++k) {
      const auto start = std::chrono::steady_clock::now();
      const auto decoded = vision::DecodeFrame(png);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count());
      if (!decoded.ok()) return 1;
    }
    std::printf("PNG decode %dx%d (%zu KiB): p50 %.2f ms, p99 %.2f ms\n", w, h, png.size() >> 10,
                Percentile(ms, 0.5), Percentile(ms, 0.99));
  }
  return 0;
}
