#include "server/cli_poses.h"

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "api/json_text.h"
#include "api/pose_json.h"
#include "core/stopwatch.h"
#include "geometry/part_analysis.h"
#include "server/cli_common.h"

namespace posedb::server {
namespace {

constexpr char kHelp[] =
    "usage: posedb poses FILE [--json] [options]\n"
    "\n"
    "Computes the stable resting poses of a rigid part on a flat table: their probabilities,\n"
    "stability measures and the 4x4 transform into each pose. FILE is a mesh (STL, OBJ, PLY,\n"
    "OFF, 3MF, glTF, ...) or a CAD file (STEP, IGES, OCCT BREP), whose mass properties then\n"
    "come exactly from its B-rep.\n"
    "\n"
    "options:\n";

std::vector<OptionSpec> Specs() {
  std::vector<OptionSpec> specs = PartOptionSpecs();
  specs.push_back({"json", false, "print the JSON document instead of a table"});
  specs.push_back({"help", false, "show this help"});
  return specs;
}

void PrintTable(const geometry::PartAnalysis& a, const std::string& path, double total_ms) {
  const geometry::MeshReport& m = a.loaded.report;
  std::printf("%s: %d vertices, %d triangles, %d bod%s, %s\n", path.c_str(), m.vertices,
              m.triangles, m.bodies, m.bodies == 1 ? "y" : "ies",
              m.watertight ? "watertight" : "not watertight");
  std::printf("hull: %zu vertices, %zu triangles, %d faces\n", a.hull.vertices.size(),
              a.hull.triangles.size(), a.poses.faces);
  const Eigen::Vector3d& c = a.mass.center_of_mass_mm;
  std::printf("mass (from the %s): %.4g mm^3, %.4g kg, centre of mass (%.3f, %.3f, %.3f) mm\n",
              std::string(geometry::MassSourceName(a.mass.source)).c_str(), a.mass.volume_mm3,
              a.mass.mass_kg, c.x(), c.y(), c.z());
  std::printf(
      "\n  #  probability  normal                    COM height  tilt    area      "
      "family\n");
  std::printf("                                            mm          deg     mm^2\n");
  for (const geometry::Pose& p : a.poses.poses) {
    std::printf("%3d  %-11.4f  (%6.3f, %6.3f, %6.3f)  %-10.3f  %-6.2f  %-8.1f  %zu\n", p.index,
                p.probability, p.normal_M.x(), p.normal_M.y(), p.normal_M.z(), p.com_height_mm,
                p.tilt_deg, p.support_area_mm2, p.family_normals_M.size());
  }
  for (const std::string& warning : a.warnings) std::printf("\nwarning: %s", warning.c_str());
  if (!a.warnings.empty()) std::printf("\n");
  std::printf("\n%zu poses in %.1f ms\n", a.poses.poses.size(), total_ms);
}

}  // namespace

int RunPosesCommand(const std::vector<std::string>& raw_args) {
  const CommandArgs parsed = ParseCommandArgs(raw_args, Specs(), kHelp);
  if (!parsed.args) return parsed.exit_code;
  const ParsedArgs* args = &*parsed.args;
  if (args->positional().size() != 1)
    return UsageError("poses needs exactly one FILE (a mesh or a STEP/IGES file)");
  const std::string& path = args->positional()[0];
  const auto options = PartOptionsFrom(*args);
  if (!options.ok()) return UsageError(options.status().message());
  const auto load_options = LoadOptionsFrom(*args);
  if (!load_options.ok()) return UsageError(load_options.status().message());

  core::Stopwatch total;
  double load_ms = 0;
  const auto analysis = AnalyzeMeshFile(path, *load_options, *options, &load_ms);
  if (!analysis.ok()) return Failure(analysis.status().WithContext(path));

  if (!args->Has("json")) {
    PrintTable(*analysis, path, total.ElapsedMs());
    return 0;
  }
  nlohmann::ordered_json document = api::PartAnalysisJson(*analysis, *options);
  const geometry::PartTimings& t = analysis->timings;
  document["timing_ms"] = {{"load", load_ms},
                           {"mass", t.mass_ms},
                           {"hull", t.hull_ms},
                           {"poses", t.poses_ms},
                           {"total", total.ElapsedMs()}};
  api::AddCadTimings(*analysis, document["timing_ms"]);
  std::printf("%s\n", api::JsonText(document, 2).c_str());
  return 0;
}

}  // namespace posedb::server
