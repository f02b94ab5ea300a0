#include "server/cli_render.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "api/json_text.h"
#include "api/pose_json.h"
#include "core/stopwatch.h"
#include "geometry/part_analysis.h"
#include "render/part_renders.h"
#include "render/renderer.h"
#include "server/cli_common.h"

namespace posedb::server {
namespace {

constexpr char kHelp[] =
    "usage: posedb render MESH --out DIR [--px-per-mm S | --size WxH] [options]\n"
    "\n"
    "Computes the stable poses of a part and renders a top view of each (shaded, mask and\n"
    "16-bit height in 0.01 mm), an overview with the support faces coloured and a contact\n"
    "sheet. Writes DIR/poses.json (the `posedb poses --json` document with each pose's images\n"
    "and render metadata), DIR/pose_<i>_{shaded,mask,height}.png, DIR/overview.png and\n"
    "DIR/contact-sheet.png. Without --px-per-mm or --size the longer image side is 512 px.\n"
    "\n"
    "options:\n";

std::vector<OptionSpec> Specs() {
  std::vector<OptionSpec> specs = {
      {"out", true, "directory to write (created if missing)"},
      {"px-per-mm", true, "image scale; the size follows from the largest pose"},
      {"size", true, "image size WxH in pixels; the scale follows (largest pose fits)"},
      {"margin-px", true, "empty border around the largest pose (default 8)"},
  };
  for (OptionSpec& spec : PartOptionSpecs()) specs.push_back(std::move(spec));
  specs.push_back({"help", false, "show this help"});
  return specs;
}

// "640x480" -> (640, 480); kInvalidArgument naming --size otherwise.
core::Status ParseSize(const std::string& text, render::TopViewOptions* options) {
  const size_t x = text.find_first_of("xX");
  const auto bad = [&text] {
    return core::InvalidArgumentError(
        "size", "--size must be WIDTHxHEIGHT in pixels, like 640x480, not '" + text + "'");
  };
  if (x == std::string::npos || x == 0 || x + 1 == text.size()) return bad();
  const std::string w = text.substr(0, x), h = text.substr(x + 1);
  if (w.find_first_not_of("0123456789") != std::string::npos ||
      h.find_first_not_of("0123456789") != std::string::npos || w.size() > 5 || h.size() > 5) {
    return bad();
  }
  options->width_px = std::atoi(w.c_str());
  options->height_px = std::atoi(h.c_str());
  if (options->width_px < 1 || options->height_px < 1) return bad();
  return core::OkStatus();
}

core::Result<render::TopViewOptions> TopViewOptionsFrom(const ParsedArgs& args) {
  render::TopViewOptions options;
  if (args.Has("px-per-mm") && args.Has("size")) {
    return core::InvalidArgumentError("usage", "give --px-per-mm or --size, not both");
  }
  POSEDB_ASSIGN_OR_RETURN(options.px_per_mm, args.GetDouble("px-per-mm", 0));
  if (args.Has("px-per-mm") && !(options.px_per_mm > 0)) {
    return core::InvalidArgumentError("px-per-mm", "--px-per-mm must be positive");
  }
  if (const auto size = args.Get("size")) POSEDB_RETURN_IF_ERROR(ParseSize(*size, &options));
  POSEDB_ASSIGN_OR_RETURN(options.margin_px, args.GetInt("margin-px", options.margin_px));
  if (options.margin_px < 0) {
    return core::InvalidArgumentError("margin-px", "--margin-px must not be negative");
  }
  return options;
}

core::Status PrepareDirectory(const std::filesystem::path& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error || !std::filesystem::is_directory(dir)) {
    return core::FailedPreconditionError("unwritable",
                                         "cannot create directory " + dir.string() +
                                             (error ? ": " + error.message() : std::string()));
  }
  return core::OkStatus();
}

core::Status WriteFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return core::FailedPreconditionError("unwritable", "cannot write " + path.string());
  return core::OkStatus();
}

std::string PoseFile(int index, const char* kind) {
  return "pose_" + std::to_string(index) + "_" + kind + ".png";
}

// Writes the PNGs and returns the document entries that name them.
core::Status WritePictures(const std::filesystem::path& dir, const geometry::PartAnalysis& a,
                           const render::PartPngs& pngs, nlohmann::json* document) {
  nlohmann::json& poses = (*document)["poses"];
  for (size_t i = 0; i < pngs.poses.size(); ++i) {
    const int index = a.poses.poses[i].index;
    const render::PosePngs& png = pngs.poses[i];
    POSEDB_RETURN_IF_ERROR(WriteFile(dir / PoseFile(index, "shaded"), png.shaded));
    POSEDB_RETURN_IF_ERROR(WriteFile(dir / PoseFile(index, "mask"), png.mask));
    POSEDB_RETURN_IF_ERROR(WriteFile(dir / PoseFile(index, "height"), png.height));
    POSEDB_RETURN_IF_ERROR(WriteFile(dir / PoseFile(index, "bottom"), png.bottom));
    poses[i]["images"] = {{"shaded", PoseFile(index, "shaded")},
                          {"mask", PoseFile(index, "mask")},
                          {"height", PoseFile(index, "height")},
                          {"bottom", PoseFile(index, "bottom")}};
    poses[i]["render"] = {{"width", png.info.width_px},
                          {"height", png.info.height_px},
                          {"px_per_mm", png.info.px_per_mm},
                          {"origin_px", {png.info.origin_px.x(), png.info.origin_px.y()}}};
  }
  POSEDB_RETURN_IF_ERROR(WriteFile(dir / "overview.png", pngs.overview));
  POSEDB_RETURN_IF_ERROR(WriteFile(dir / "contact-sheet.png", pngs.contact_sheet));
  (*document)["overview"] = "overview.png";
  (*document)["contact_sheet"] = "contact-sheet.png";
  return core::OkStatus();
}

}  // namespace

int RunRenderCommand(const std::vector<std::string>& raw_args) {
  const CommandArgs parsed = ParseCommandArgs(raw_args, Specs(), kHelp);
  if (!parsed.args) return parsed.exit_code;
  const ParsedArgs* args = &*parsed.args;
  if (args->positional().size() != 1) return UsageError("render needs exactly one MESH file");
  const std::string& path = args->positional()[0];
  const std::optional<std::string> out = args->Get("out");
  if (!out || out->empty()) return UsageError("render needs --out DIR");
  const auto top_view = TopViewOptionsFrom(*args);
  if (!top_view.ok()) return UsageError(top_view.status().message());
  const auto options = PartOptionsFrom(*args);
  if (!options.ok()) return UsageError(options.status().message());
  const auto load_options = LoadOptionsFrom(*args);
  if (!load_options.ok()) return UsageError(load_options.status().message());
  const std::filesystem::path dir(*out);
  if (core::Status status = PrepareDirectory(dir); !status.ok()) return Failure(status);

  core::Stopwatch total;
  core::Stopwatch step;
  double load_ms = 0;
  const auto analysis = AnalyzeMeshFile(path, *load_options, *options, &load_ms);
  if (!analysis.ok()) return Failure(analysis.status().WithContext(path));
  const double analysis_ms = step.Lap() - load_ms;

  auto renderer = render::CreateOsMesaRenderer();
  if (!renderer.ok()) return Failure(renderer.status());
  render::PartRenderOptions render_options;
  render_options.top_view = *top_view;
  const auto renders = render::RenderPart(**renderer, *analysis, render_options);
  if (!renders.ok()) return Failure(renders.status().WithContext(path));
  const double render_ms = step.Lap();
  const auto pngs = render::EncodePartRenders(*renders);
  if (!pngs.ok()) return Failure(pngs.status());
  const double encode_ms = step.Lap();

  nlohmann::json document = api::PartAnalysisJson(*analysis, *options);
  if (core::Status s = WritePictures(dir, *analysis, *pngs, &document); !s.ok()) return Failure(s);
  document["renderer"] = (*renderer)->Description();
  document["timing_ms"] = {{"load", load_ms},
                           {"analysis", analysis_ms},
                           {"render", render_ms},
                           {"encode", encode_ms},
                           {"total", total.ElapsedMs()}};
  if (core::Status s = WriteFile(dir / "poses.json", api::JsonText(document, 2) + "\n"); !s.ok()) {
    return Failure(s);
  }
  std::printf("%s: %zu poses rendered into %s in %.0f ms\n", path.c_str(),
              analysis->poses.poses.size(), dir.string().c_str(), total.ElapsedMs());
  return 0;
}

}  // namespace posedb::server
