// match_scene_benchmark: vision::MatchFrame on realistic perspective cell frames (issue 15,
// "What must show"; bench/RESULTS.md, "Matching on perspective cell frames").
//
// Models are analysed, rendered and indexed by posedb as the server does (tests/vision/
// synthetic.h); frames come from the independent renderer of tests/support/cell_frames.h: a
// 1280 x 960 camera 500 mm above the table, fx = fy = 2500 px (0.2 mm/px on the table), tilted
// 2.5 degrees with k1 = -0.15 and 10 degrees with k1 = -0.25; Lambert shading, an illumination
// gradient, exposure, blur and noise; the empty table registered as the background. Each
// isolated frame holds 1 to 8 parts in random stable poses, angles and positions whose apparent
// footprints are at least 5 mm apart; each touching frame two parts whose footprints touch.
//
// usage: match_scene_benchmark [--frames N] [--touching N] [--seed S] [--repeat N]
//                              [--camera 0|1] [--write-failures DIR]
//   --frames: isolated frames per camera (default 36, about 160 parts);
//   --repeat: matches of each isolated frame (default 1); its time is their median (for a
//     profiler: with --repeat 10 the matcher, not the frame renderer, dominates the run);
//   --touching: touching frames per camera (default 20);
//   --camera: only the first (tilt 2.5 degrees) or the second (tilt 10) camera;
//   --only F: of the isolated frames only the F-th (0-based; the scenes are drawn as without);
//   --write-failures: the frames with a missed, wrong or imprecise part as PNG, with a note;
//   --save DIR: also the model indexes and each isolated frame with its empty table, raw; and
//     for bench/match_cell_server.sh, which sends them through a real server: each model as
//     binary STL, each frame as PNG, JPEG and raw gray with its camera (JSON), its empty table
//     (PNG) and its true parts;
//   --replay DIR: only matches the saved frames (once to warm up, then --repeat times each)
//     against the saved indexes, without rendering anything: a run short enough for valgrind
//     --tool=callgrind --toggle-collect='*MeasuredMatch*', whose instruction counts are the
//     measure of the matcher's work where the machine has no performance counters.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <numeric>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <linux/perf_event.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "core/png.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"
#include "tests/vision/cell_scenes.h"
#include "vision/matcher.h"
#include "vision/opencv_threads.h"
#include "vision/pose_index.h"
#include "vision/segment.h"

namespace {

using namespace posedb;  // NOLINT: a benchmark's main file
using testing::CellSetup;
using testing::PartOutcome;
using testing::SceneModel;
using testing::TruePart;

// Tall: a pose whose hull rises above this (mm).
constexpr double kTallMm = 20;
// Issue 15's criteria.
constexpr double kAddSMm = 1;
constexpr double kConfidentComMm = 2;

struct CameraSpec {
  const char* name;
  double tilt_deg;
  double k1;
};

struct Options {
  int frames = 36;
  int touching = 20;
  int camera = -1;  // both
  std::uint64_t seed = 1;
  int repeat = 1;
  int only = -1;  // every isolated frame
  std::string failures_dir;
  std::string save_dir;
  std::string replay_dir;
};

// A saved frame: width and height as two 32-bit integers, then the gray pixels.
void SaveRaw(const std::string& path, const vision::GrayImage& image) {
  std::ofstream out(path, std::ios::binary);
  const std::int32_t size[2] = {image.width, image.height};
  out.write(reinterpret_cast<const char*>(size), sizeof size);
  out.write(reinterpret_cast<const char*>(image.pixels.data()),
            static_cast<std::streamsize>(image.pixels.size()));
}

void WritePng(const std::string& path, const vision::GrayImage& image) {
  const auto png = core::EncodePng(image);
  std::ofstream(path, std::ios::binary) << (png.ok() ? *png : std::string());
}

// What bench/match_cell_server.sh needs of a frame: the camera as the API takes it
// (openapi.yaml, CameraInput: X_CT with intrinsics and distortion), the frame as a camera
// would send it (PNG, JPEG at quality 95, and raw gray), the empty table as PNG, and the true
// parts (model number, rest origin on the table in mm), one per line.
void SaveForServer(const std::string& base, const CellSetup& setup, const vision::GrayImage& frame,
                   const vision::GrayImage& table, const std::vector<TruePart>& parts) {
  const auto& c = setup.camera;
  const Eigen::Matrix4d X_CT = c.X_CT.matrix();
  std::string json = "{\"intrinsics\":{\"fx\":" + std::to_string(c.intrinsics.fx) +
                     ",\"fy\":" + std::to_string(c.intrinsics.fy) +
                     ",\"cx\":" + std::to_string(c.intrinsics.cx) +
                     ",\"cy\":" + std::to_string(c.intrinsics.cy) + "},\"distortion\":[";
  for (size_t k = 0; k < c.distortion.size(); ++k) {
    json += (k ? "," : "") + std::to_string(c.distortion[k]);
  }
  json += "],\"X_CT\":[";
  for (int r = 0; r < 4; ++r) {
    char row[160];
    std::snprintf(row, sizeof row, "%s[%.12g,%.12g,%.12g,%.12g]", r ? "," : "", X_CT(r, 0),
                  X_CT(r, 1), X_CT(r, 2), X_CT(r, 3));
    json += row;
  }
  std::ofstream(base + ".camera.json") << json << "]}\n";
  WritePng(base + ".png", frame);
  WritePng(base + ".table.png", table);
  const cv::Mat pixels(frame.height, frame.width, CV_8UC1,
                       const_cast<std::uint8_t*>(frame.pixels.data()));
  cv::imwrite(base + ".jpg", pixels, {cv::IMWRITE_JPEG_QUALITY, 95});
  std::ofstream(base + ".gray", std::ios::binary)
      .write(reinterpret_cast<const char*>(frame.pixels.data()),
             static_cast<std::streamsize>(frame.pixels.size()));
  std::ofstream truth(base + ".truth");
  for (const TruePart& t : parts) truth << t.model << " " << t.x_mm << " " << t.y_mm << "\n";
}

std::optional<vision::GrayImage> LoadRaw(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::int32_t size[2] = {0, 0};
  if (!in.read(reinterpret_cast<char*>(size), sizeof size) || size[0] <= 0 || size[1] <= 0) {
    return std::nullopt;
  }
  vision::GrayImage image(size[0], size[1]);
  if (!in.read(reinterpret_cast<char*>(image.pixels.data()),
               static_cast<std::streamsize>(image.pixels.size()))) {
    return std::nullopt;
  }
  return image;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// User-space instructions of this thread and of the threads it starts from now on (a matcher's
// helpers are joined before MatchFrame returns): a measure of the matcher's work that the
// other load of a shared 2-core machine does not change, unlike its time. Unavailable (-1)
// where perf events are not allowed.
class InstructionCounter {
 public:
  InstructionCounter() {
    perf_event_attr attr{};
    attr.size = sizeof(attr);
    attr.type = PERF_TYPE_HARDWARE;
    attr.config = PERF_COUNT_HW_INSTRUCTIONS;
    attr.exclude_kernel = 1;
    attr.exclude_hv = 1;
    attr.inherit = 1;
    fd_ = static_cast<int>(syscall(SYS_perf_event_open, &attr, 0, -1, -1, 0));
  }
  ~InstructionCounter() {
    if (fd_ >= 0) close(fd_);
  }
  InstructionCounter(const InstructionCounter&) = delete;
  InstructionCounter& operator=(const InstructionCounter&) = delete;
  long long Read() const {
    long long value = -1;
    if (fd_ < 0 || read(fd_, &value, sizeof(value)) != sizeof(value)) return -1;
    return value;
  }

 private:
  int fd_ = -1;
};

// CPU seconds (user and system) of the whole process so far: around a match, the matcher's
// threads' work (the benchmark does nothing else meanwhile). Unlike the instruction count it
// grows when the other load slows the cores down, but far less than the wall time; it is what
// there is on a virtual machine without hardware performance counters.
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

struct Group {
  int parts = 0;
  int found = 0;        // a reported part there
  int right_model = 0;  // ... of the true model
  int pose_right = 0;   // ... the true pose reported or offered
  int distinct = 0;     // parts whose pose has no silhouette twin at the camera's resolution
  int distinct_right = 0;
  int ambiguous = 0;  // answers (of found parts) offering other poses or placements
  int add_s_ok = 0;
  std::vector<double> com_mm;  // of found parts in the right pose
  std::vector<double> angle_deg;
};

struct Stats {
  int frames = 0;
  Group all;
  std::map<std::string, Group> by_model;
  Group flat, tall;
  std::map<std::string, int> missed_reasons;  // per missed true part
  std::map<std::string, int> unmatched;       // every unmatched blob's reason
  // Isolated frames: answers that are no true part's (none is found by them), and of those
  // the ones offered as ambiguous.
  int phantoms = 0;
  int phantoms_ambiguous = 0;
  std::vector<double> total_ms;
  std::vector<double> segment_ms, measure_ms, classify_ms;
  std::vector<double> giga_instructions;  // per match (negative: no counter here)
  std::vector<double> cpu_ms;             // per match
  int touching_frames = 0;
  int touching_parts = 0;
  int touching_reported = 0;
  int touching_ambiguous = 0;
  int touching_wrong = 0;
  std::map<std::string, int> touching_unmatched;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1);
  return v[k];
}

double Max(const std::vector<double>& v) {
  return v.empty() ? 0 : *std::max_element(v.begin(), v.end());
}

double Percent(int n, int d) { return d == 0 ? 0 : 100.0 * n / d; }

void Add(Group& g, const PartOutcome& o, bool twin) {
  ++g.parts;
  g.distinct += !twin;
  if (o.match == nullptr) return;
  ++g.found;
  g.right_model += o.right_model;
  g.pose_right += o.pose_right;
  g.distinct_right += !twin && o.pose_right && !o.ambiguous;
  g.ambiguous += o.ambiguous;
  g.add_s_ok += o.add_s_mm < kAddSMm;
  if (!o.pose_right) return;
  g.com_mm.push_back(o.com_error_mm);
  g.angle_deg.push_back(o.angle_error_deg);
}

std::vector<SceneModel> Models() {
  std::vector<SceneModel> models;
  const auto add = [&](const char* name, testing::RenderedPart part) {
    std::fprintf(stderr, "model %s\n", name);
    models.push_back(testing::SceneModelOf(name, std::move(part)));
  };
  add("lbracket_50x30", testing::RenderMesh(testing::LBracket(50, 30, 5, 20)));
  add("hexnut_24", testing::RenderMesh(testing::HexNut(24, 10, 12)));
  add("box_30x20x10", testing::RenderMesh(testing::Box(30, 20, 10)));
  add("openbeam_brace", testing::RenderMeshFile(testing::TestDataFile("lbracket.stl")));
  add("corner_bracket",
      testing::RenderMeshFile(testing::CorpusMesh("openbuilds-generated/corner_bracket.stl")));
  add("raspberry_cover",
      testing::RenderMeshFile(testing::CorpusMesh("prusa-i3-mk3s/raspberry_cover.stl")));
  add("lbracket_40x25_flat", testing::RenderMesh(testing::LBracket(40, 25, 4, 6)));
  add("x_end_idler", testing::RenderMeshFile(testing::CorpusMesh("prusa-i3-mk3s/x-end-idler.stl")));
  add("m3x10_screw",
      testing::RenderMeshFile(testing::CorpusMesh("debian-prusaslicer-shapes/M3x10_screw.stl")));
  return models;
}

void PrintModels(const std::vector<SceneModel>& models) {
  std::printf(
      "| model | poses | twins at 0.3 mm | with gaps (columns with one) | footprint radius (mm) "
      "| height (mm) |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: | ---: |\n");
  for (const SceneModel& m : models) {
    int twins = 0, gapped = 0;
    size_t columns = 0, gaps = 0;
    for (const auto& t : m.index.poses) {
      twins += !m.index.TwinsOf(t.pose_index, 0.3).empty();
      gapped += !t.gap_low_cmm.empty();
      columns += static_cast<size_t>(std::count(t.mask.begin(), t.mask.end(), 1));
      gaps += t.gap_low_cmm.size() -
              static_cast<size_t>(std::count(t.gap_low_cmm.begin(), t.gap_low_cmm.end(), 0));
    }
    const auto [rlo, rhi] = std::minmax_element(m.radius_mm.begin(), m.radius_mm.end());
    const auto [hlo, hhi] = std::minmax_element(m.height_mm.begin(), m.height_mm.end());
    std::printf("| %s | %zu | %d | %d (%.0f %%) | %.1f to %.1f | %.1f to %.1f |\n", m.name.c_str(),
                m.index.poses.size(), twins, gapped, 100.0 * gaps / std::max<size_t>(1, columns),
                *rlo, *rhi, *hlo, *hhi);
  }
}

// One part's line for the failure notes.
std::string Note(const std::vector<SceneModel>& models, const CellSetup& setup, const TruePart& t,
                 const PartOutcome& o) {
  const Eigen::Vector2d px = setup.model.PixelOfPoint(testing::ComOf(models[t.model], t.X_TM));
  char line[512];
  std::snprintf(line, sizeof line,
                "%s pose %d at (%.1f, %.1f) mm, px (%.0f, %.0f), theta %.1f deg, height %.1f: %s "
                "pose %d%s, com %.3f mm, angle %.3f deg, add-s %.3f mm%s\n",
                models[t.model].name.c_str(), t.pose, t.x_mm, t.y_mm, px.x(), px.y(),
                t.theta_rad * 180 / M_PI, models[t.model].height_mm[static_cast<size_t>(t.pose)],
                o.match ? o.match->model_id.c_str() : "missed", o.match ? o.match->pose_index : -1,
                o.ambiguous ? " (ambiguous)" : "", o.com_error_mm, o.angle_error_deg, o.add_s_mm,
                o.match ? "" : (" [" + o.unmatched_reason + "]").c_str());
  return line;
}

// What a frame holds and what the matcher answered, for --write-failures.
std::string FrameNote(const std::vector<SceneModel>& models, const CellSetup& setup,
                      const std::vector<TruePart>& parts, const vision::MatchResult& result) {
  std::string note;
  const auto outcomes = testing::Evaluate(models, setup, parts, result);
  for (size_t k = 0; k < parts.size(); ++k)
    note += "true: " + Note(models, setup, parts[k], outcomes[k]);
  for (const vision::PartMatch& m : result.parts) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "answer: %s pose %d at (%.1f, %.1f) mm, theta %.1f deg, score %.3f, margin %.3f, "
                  "scale %.3f%s\n",
                  m.model_id.c_str(), m.pose_index, m.x_mm, m.y_mm, m.theta_deg, m.score, m.margin,
                  m.scale, m.ambiguous ? " (ambiguous)" : "");
    note += line;
    for (const vision::PoseAlternative& a : m.alternatives) {
      std::snprintf(line, sizeof line,
                    "  or: %s pose %d at (%.1f, %.1f) mm, theta %.1f deg, score %.3f\n",
                    a.model_id.c_str(), a.pose_index, a.x_mm, a.y_mm, a.theta_deg, a.score);
      note += line;
    }
  }
  for (const vision::UnmatchedBlob& u : result.unmatched) {
    note += "unmatched: " + u.reason + ", best score " + std::to_string(u.best_score) + "\n";
  }
  return note;
}

bool Failed(const PartOutcome& o) {
  return !o.match || !o.pose_right || o.com_error_mm > 0.3 || o.angle_error_deg > 0.5;
}

void IsolatedFrames(const std::vector<SceneModel>& models, const vision::IndexSnapshot& snapshot,
                    const CellSetup& setup, const std::string& name, const Options& options,
                    Stats& stats) {
  testing::SceneRandom random(options.seed * 1000 + static_cast<std::uint64_t>(setup.tilt_deg));
  for (int f = 0; f < options.frames; ++f) {
    const int count = 1 + static_cast<int>(random.Index(8));
    const auto parts = testing::IsolatedParts(models, setup, {}, count, 5, random);
    const testing::SceneLook look = testing::RandomLook(random);
    const auto seed = static_cast<std::uint32_t>(random.Next());
    if (options.only >= 0 && f != options.only) continue;
    const testing::CellFrame frame = testing::SceneFrame(models, setup, parts, look, seed);
    const vision::GrayImage table = testing::EmptyTable(setup, look, seed + 1);
    vision::MatchOptions match;
    match.background = table;
    const vision::GrayImage table_low = vision::LowResolutionBackground(table);  // per camera
    match.background_low = table_low;
    if (!options.save_dir.empty()) {
      const std::string base = options.save_dir + "/" + name + "_" + std::to_string(f);
      SaveRaw(base + ".frame", frame.image);
      SaveRaw(base + ".table", table);
      SaveForServer(base, setup, frame.image, table, parts);
    }
    if (f == 0) (void)vision::MatchFrame(snapshot, setup.model, frame.image, match);  // warm
    std::vector<double> repeats;
    core::Result<vision::MatchResult> result = core::InternalError("not_matched", "not matched");
    std::vector<double> instructions;
    std::vector<double> cpu_ms;
    for (int r = 0; r < std::max(1, options.repeat); ++r) {
      const InstructionCounter counter;
      const double cpu_start = ProcessCpuSeconds();
      result = vision::MatchFrame(snapshot, setup.model, frame.image, match);
      cpu_ms.push_back(1e3 * (ProcessCpuSeconds() - cpu_start));
      instructions.push_back(static_cast<double>(counter.Read()) * 1e-9);
      if (!result.ok()) {
        std::fprintf(stderr, "frame %d: %s\n", f, result.status().ToString().c_str());
        std::exit(1);
      }
      repeats.push_back(result->timing.total_ms);
    }
    ++stats.frames;
    stats.total_ms.push_back(Percentile(repeats, 0.5));
    stats.giga_instructions.push_back(Percentile(instructions, 0.5));
    stats.cpu_ms.push_back(Percentile(cpu_ms, 0.5));
    stats.segment_ms.push_back(result->timing.segment_ms);
    stats.measure_ms.push_back(result->timing.measure_ms);
    stats.classify_ms.push_back(result->timing.classify_ms);
    for (const auto& u : result->unmatched) ++stats.unmatched[u.reason];
    const auto outcomes = testing::Evaluate(models, setup, parts, *result);
    std::string notes;
    for (size_t k = 0; k < parts.size(); ++k) {
      const TruePart& t = parts[k];
      const PartOutcome& o = outcomes[k];
      const SceneModel& m = models[t.model];
      const bool twin = !m.index.TwinsOf(t.pose, 0.3).empty();
      Add(stats.all, o, twin);
      Add(stats.by_model[m.name], o, twin);
      Add(m.height_mm[static_cast<size_t>(t.pose)] > kTallMm ? stats.tall : stats.flat, o, twin);
      if (!o.match) ++stats.missed_reasons[o.unmatched_reason];
      if (Failed(o)) notes += Note(models, setup, t, o);
    }
    for (const vision::PartMatch& answer : result->parts) {
      const bool found_a_part =
          std::any_of(outcomes.begin(), outcomes.end(),
                      [&](const PartOutcome& o) { return o.match == &answer; });
      if (found_a_part) continue;
      ++stats.phantoms;
      stats.phantoms_ambiguous += answer.ambiguous;
      notes += "answer with no true part: " + answer.model_id + " pose " +
               std::to_string(answer.pose_index) + (answer.ambiguous ? " (ambiguous)\n" : "\n");
    }
    if (!notes.empty() && !options.failures_dir.empty()) {
      const std::string base = options.failures_dir + "/" + name + "_" + std::to_string(f);
      WritePng(base + ".png", frame.image);
      std::ofstream(base + ".txt") << notes << "\n" << FrameNote(models, setup, parts, *result);
    }
    std::fprintf(stderr, "%s isolated frame %d/%d: %zu parts, %.1f ms\n%s", name.c_str(), f + 1,
                 options.frames, parts.size(), stats.total_ms.back(), notes.c_str());
  }
}

void TouchingFrames(const std::vector<SceneModel>& models, const vision::IndexSnapshot& snapshot,
                    const CellSetup& setup, const std::string& name, const Options& options,
                    Stats& stats) {
  testing::SceneRandom random(options.seed * 2000 + static_cast<std::uint64_t>(setup.tilt_deg));
  for (int f = 0; f < options.touching; ++f) {
    const auto parts = testing::TouchingPair(models, setup, {}, random);
    const testing::SceneLook look = testing::RandomLook(random);
    const auto seed = static_cast<std::uint32_t>(random.Next());
    const testing::CellFrame frame = testing::SceneFrame(models, setup, parts, look, seed);
    const vision::GrayImage table = testing::EmptyTable(setup, look, seed + 1);
    vision::MatchOptions match;
    match.background = table;
    const auto result = vision::MatchFrame(snapshot, setup.model, frame.image, match);
    if (!result.ok()) {
      std::fprintf(stderr, "touching frame %d: %s\n", f, result.status().ToString().c_str());
      std::exit(1);
    }
    ++stats.touching_frames;
    stats.touching_parts += static_cast<int>(parts.size());
    stats.touching_reported += static_cast<int>(result->parts.size());
    for (const auto& p : result->parts) stats.touching_ambiguous += p.ambiguous;
    for (const auto& u : result->unmatched) ++stats.touching_unmatched[u.reason];
    const int wrong = testing::ConfidentWrong(models, parts, *result, kConfidentComMm);
    stats.touching_wrong += wrong;
    if (wrong > 0 && !options.failures_dir.empty()) {
      const std::string base = options.failures_dir + "/" + name + "_touching_" + std::to_string(f);
      WritePng(base + ".png", frame.image);
      std::ofstream(base + ".txt") << FrameNote(models, setup, parts, *result);
    }
    std::fprintf(stderr, "%s touching frame %d/%d: %zu reported, %d confidently wrong\n",
                 name.c_str(), f + 1, options.touching, result->parts.size(), wrong);
  }
}

std::string Histogram(const std::map<std::string, int>& h) {
  std::string s;
  for (const auto& [reason, n] : h) s += (s.empty() ? "" : ", ") + reason + " " + std::to_string(n);
  return s.empty() ? "none" : s;
}

void PrintGroupRow(const std::string& name, const Group& g) {
  std::printf(
      "| %s | %d | %d | %d | %.1f %% | %.1f %% (%d) | %d | %.1f %% | %.3f / %.3f / %.3f | %.3f / "
      "%.3f |\n",
      name.c_str(), g.parts, g.found, g.right_model, Percent(g.pose_right, g.found),
      Percent(g.distinct_right, g.distinct), g.distinct, g.ambiguous, Percent(g.add_s_ok, g.found),
      Percentile(g.com_mm, 0.5), Percentile(g.com_mm, 0.95), Max(g.com_mm),
      Percentile(g.angle_deg, 0.5), Percentile(g.angle_deg, 0.95));
}

void Report(const std::string& name, const Stats& s) {
  std::printf("\n### %s\n\n", name.c_str());
  std::printf(
      "Isolated: %d frames, %d parts. Match time (MatchResult::timing.total_ms) p50 %.1f ms, p99 "
      "%.1f ms.\n\n",
      s.frames, s.all.parts, Percentile(s.total_ms, 0.5), Percentile(s.total_ms, 0.99));
  std::printf(
      "Per frame p50: segment %.1f ms; measure %.1f ms and classify %.1f ms, summed over the "
      "blobs (which run on MatchOptions::threads threads).\n\n",
      Percentile(s.segment_ms, 0.5), Percentile(s.measure_ms, 0.5), Percentile(s.classify_ms, 0.5));
  if (!s.giga_instructions.empty() && s.giga_instructions.front() >= 0) {
    std::printf(
        "Work per frame (user-space instructions of the match, all its threads; independent of "
        "the machine's other load): p50 %.3f G, p99 %.3f G, sum %.2f G.\n\n",
        Percentile(s.giga_instructions, 0.5), Percentile(s.giga_instructions, 0.99),
        std::accumulate(s.giga_instructions.begin(), s.giga_instructions.end(), 0.0));
  } else {
    std::printf(
        "Work per frame in instructions: not counted (no hardware performance counters "
        "on this machine).\n\n");
  }
  std::printf(
      "CPU time per frame (user and system, all the matcher's threads): p50 %.1f ms, p99 %.1f "
      "ms, sum %.0f ms.\n\n",
      Percentile(s.cpu_ms, 0.5), Percentile(s.cpu_ms, 0.99),
      std::accumulate(s.cpu_ms.begin(), s.cpu_ms.end(), 0.0));
  std::printf(
      "| parts | n | found | right model reported | pose right, reported or offered (of found) | "
      "pose right and decided, "
      "distinct silhouettes (n) | ambiguous answers | ADD-S < 1 mm (of found) | COM error "
      "p50 / p95 / max (mm) | angle error p50 / p95 (deg) |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  PrintGroupRow("all", s.all);
  PrintGroupRow("flat (<= 20 mm)", s.flat);
  PrintGroupRow("tall (> 20 mm)", s.tall);
  for (const auto& [model, g] : s.by_model) PrintGroupRow(model, g);
  std::printf("\nMissed parts by reason: %s. Unmatched blobs by reason: %s.\n",
              Histogram(s.missed_reasons).c_str(), Histogram(s.unmatched).c_str());
  std::printf("Answers in isolated frames that are no true part: %d (%d of them ambiguous).\n",
              s.phantoms, s.phantoms_ambiguous);
  std::printf(
      "Touching: %d frames of 2 parts, %d reported parts (%d ambiguous), %d confidently wrong; "
      "unmatched blobs: %s.\n",
      s.touching_frames, s.touching_reported, s.touching_ambiguous, s.touching_wrong,
      Histogram(s.touching_unmatched).c_str());
  std::fflush(stdout);
}

std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

std::string Today() {
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M", std::localtime(&now));
  return date;
}

// The replay's measured matches, apart from its warm-up: valgrind --tool=callgrind
// --toggle-collect='*MeasuredMatch*' counts these alone.
[[gnu::noinline]] core::Result<vision::MatchResult> MeasuredMatch(
    const vision::IndexSnapshot& snapshot, const vision::CameraModel& camera,
    const vision::GrayImage& frame, const vision::MatchOptions& options) {
  return vision::MatchFrame(snapshot, camera, frame, options);
}

// --replay: the saved frames of each camera matched against the saved indexes, each once to
// warm up (the lattices are built on first use) and then --repeat times.
int Replay(const Options& options, const std::vector<CameraSpec>& cameras) {
  vision::IndexSnapshot snapshot;
  snapshot.version = 1;
  for (int k = 0;; ++k) {
    const std::string bytes =
        ReadFile(options.replay_dir + "/model_" + std::to_string(k) + ".index");
    if (bytes.empty()) break;
    auto index = vision::DeserializeModelIndex(bytes);
    if (!index.ok()) {
      std::fprintf(stderr, "model %d: %s\n", k, index.status().ToString().c_str());
      return 1;
    }
    snapshot.models[index->model_id] = std::make_shared<const vision::ModelIndex>(*index);
  }
  if (snapshot.models.empty()) {
    std::fprintf(stderr, "no saved model indexes in %s\n", options.replay_dir.c_str());
    return 1;
  }
  for (const CameraSpec& c : cameras) {
    if (options.camera >= 0 && &c != &cameras[options.camera]) continue;
    const CellSetup setup = testing::CellSetupOf(500, c.tilt_deg, c.k1);
    const std::string tag = "tilt" + std::to_string(static_cast<int>(c.tilt_deg * 10));
    std::vector<double> total_ms;
    for (int f = 0; f < options.frames; ++f) {
      const std::string base = options.replay_dir + "/" + tag + "_" + std::to_string(f);
      const auto frame = LoadRaw(base + ".frame");
      const auto table = LoadRaw(base + ".table");
      if (!frame || !table) break;
      vision::MatchOptions match;
      match.background = *table;
      const vision::GrayImage table_low = vision::LowResolutionBackground(*table);
      match.background_low = table_low;
      (void)vision::MatchFrame(snapshot, setup.model, *frame, match);
      for (int r = 0; r < std::max(1, options.repeat); ++r) {
        const auto result = MeasuredMatch(snapshot, setup.model, *frame, match);
        if (!result.ok()) {
          std::fprintf(stderr, "%s: %s\n", base.c_str(), result.status().ToString().c_str());
          return 1;
        }
        total_ms.push_back(result->timing.total_ms);
      }
    }
    std::printf("%s, replayed: %zu matches, p50 %.1f ms, p99 %.1f ms\n", c.name, total_ms.size(),
                Percentile(total_ms, 0.5), Percentile(total_ms, 0.99));
  }
  return 0;
}

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames") o.frames = std::atoi(argv[i + 1]);
    if (flag == "--touching") o.touching = std::atoi(argv[i + 1]);
    if (flag == "--seed") o.seed = std::strtoull(argv[i + 1], nullptr, 10);
    if (flag == "--repeat") o.repeat = std::atoi(argv[i + 1]);
    if (flag == "--camera") o.camera = std::atoi(argv[i + 1]);
    if (flag == "--only") o.only = std::atoi(argv[i + 1]);
    if (flag == "--write-failures") o.failures_dir = argv[i + 1];
    if (flag == "--save") o.save_dir = argv[i + 1];
    if (flag == "--replay") o.replay_dir = argv[i + 1];
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options options = Parse(argc, argv);
  vision::RunOpenCvOnCallerThreads();  // as the server runs (vision/opencv_threads.h)
  const std::vector<CameraSpec> cameras = {{"tilt 2.5 deg, k1 -0.15", 2.5, -0.15},
                                           {"tilt 10 deg, k1 -0.25", 10, -0.25}};
  if (!options.replay_dir.empty()) return Replay(options, cameras);
  const auto start = std::chrono::steady_clock::now();
  const std::vector<SceneModel> models = Models();
  if (!options.save_dir.empty()) {
    for (size_t k = 0; k < models.size(); ++k) {
      const std::string base = options.save_dir + "/model_" + std::to_string(k);
      std::ofstream(base + ".index", std::ios::binary)
          << vision::SerializeModelIndex(models[k].index);
      testing::WriteBinaryStl(base + ".stl", models[k].rendered.analysis.loaded.mesh);
    }
  }
  const vision::IndexSnapshot snapshot = testing::SnapshotOf(models);
  std::printf("match_scene_benchmark --frames %d --touching %d --seed %llu --repeat %d\n",
              options.frames, options.touching, static_cast<unsigned long long>(options.seed),
              options.repeat);
  std::printf("machine: %s, nproc %u, %s\n\n", CpuModel().c_str(),
              std::thread::hardware_concurrency(), Today().c_str());
  PrintModels(models);
  for (const auto& c : cameras) {
    if (options.camera >= 0 && &c != &cameras[options.camera]) continue;
    const CellSetup setup = testing::CellSetupOf(500, c.tilt_deg, c.k1);
    const std::string tag = "tilt" + std::to_string(static_cast<int>(c.tilt_deg * 10));
    Stats stats;
    IsolatedFrames(models, snapshot, setup, tag, options, stats);
    TouchingFrames(models, snapshot, setup, tag, options, stats);
    const double mm_per_px = std::sqrt(std::abs(setup.model.Jacobian({640, 480}).determinant()));
    char title[160];
    std::snprintf(title, sizeof title, "1280 x 960, 500 mm up, %s (%.3f mm/px at the centre)",
                  c.name, mm_per_px);
    Report(title, stats);
  }
  std::printf("\nwall time %.0f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}
