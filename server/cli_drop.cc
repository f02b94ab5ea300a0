#include "server/cli_drop.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "api/drop_json.h"
#include "api/json_text.h"
#include "api/model_options.h"
#include "core/stopwatch.h"
#include "geometry/part_analysis.h"
#include "physics/drop_statistics.h"
#include "physics/landing_estimate.h"
#include "server/cli_common.h"

namespace posedb::server {
namespace {

constexpr char kHelp[] =
    "usage: posedb drop MESH [--drops N] [--restitution R] [--friction F] [--height-mm H]\n"
    "                        [--seed S] [--threads T] [--json | --csv] [options]\n"
    "\n"
    "Validates the computed stable poses with a simulated drop test (Bullet): N drops from\n"
    "random orientations onto a plane, each rest orientation matched to a computed pose.\n"
    "Reports per pose the landing frequency with its 95% interval beside the pose's\n"
    "probability (the landing estimate of `posedb poses`, under --protocol, or with\n"
    "--probability quasi-static the capture regions) and its quasi-static probability, Type I\n"
    "errors (computed poses that never occurred), Type II errors (landed poses the\n"
    "computation missed) and the total variation distance to both.\n"
    "\n"
    "options:\n";

std::vector<OptionSpec> Specs() {
  std::vector<OptionSpec> specs = PartOptionSpecs();
  specs.push_back({"drops", true, "number of drops (default 5000)"});
  specs.push_back({"height-mm", true, "release height of the lowest point (default 500)"});
  specs.push_back({"restitution", true, "coefficient of restitution, 0..1 (default 0)"});
  specs.push_back({"friction", true, "friction coefficient (default 0.5)"});
  specs.push_back({"seed", true, "random seed, a non-negative integer (default 1)"});
  specs.push_back({"threads", true, "worker threads (default: all cores)"});
  specs.push_back({"match-tol-deg", true,
                   "rest direction to pose normal tolerance (default: normal-tol-deg + 1, "
                   "at least 3)"});
  specs.push_back({"cluster-deg", true,
                   "unmatched rest directions chain into one cluster within (default 10)"});
  specs.push_back({"max-spin-rad-s", true, "spin at release up to this (default 1)"});
  specs.push_back({"horizontal-speed-mm-s", true, "horizontal speed at release (default 0)"});
  specs.push_back({"probability", true,
                   "the poses' probability: drop (the landing estimate, default) or quasi-static"});
  specs.push_back({"protocol", true, "the landing estimate's protocol, as for posedb poses"});
  specs.push_back({"estimate-budget-s", true, "seconds the landing estimate may take (default 3)"});
  specs.push_back({"json", false, "print the drop result as JSON"});
  specs.push_back({"csv", false, "print the per-pose table as CSV"});
  specs.push_back({"help", false, "show this help"});
  return specs;
}

core::Result<std::uint64_t> SeedFrom(const ParsedArgs& args, std::uint64_t fallback) {
  const std::optional<std::string> text = args.Get("seed");
  if (!text) return fallback;
  std::uint64_t seed = 0;
  const char* end = text->data() + text->size();
  const auto [ptr, ec] = std::from_chars(text->data(), end, seed);
  if (text->empty() || ec != std::errc() || ptr != end) {
    return core::InvalidArgumentError("seed",
                                      "--seed must be a non-negative integer, not '" + *text + "'");
  }
  return seed;
}

core::Result<physics::DropParams> DropParamsFrom(const ParsedArgs& args,
                                                 const geometry::PartOptions& part) {
  physics::DropParams p;
  POSEDB_ASSIGN_OR_RETURN(p.drops, args.GetInt("drops", p.drops));
  POSEDB_ASSIGN_OR_RETURN(p.height_mm, args.GetDouble("height-mm", p.height_mm));
  POSEDB_ASSIGN_OR_RETURN(p.restitution, args.GetDouble("restitution", p.restitution));
  POSEDB_ASSIGN_OR_RETURN(p.friction, args.GetDouble("friction", p.friction));
  POSEDB_ASSIGN_OR_RETURN(p.seed, SeedFrom(args, p.seed));
  POSEDB_ASSIGN_OR_RETURN(p.max_spin_rad_s, args.GetDouble("max-spin-rad-s", p.max_spin_rad_s));
  POSEDB_ASSIGN_OR_RETURN(p.horizontal_speed_mm_s,
                          args.GetDouble("horizontal-speed-mm-s", p.horizontal_speed_mm_s));
  // A rest direction lies within the face-merging tolerance of its merged face's normal.
  const double match_default = std::max(p.match_tol_deg, part.poses.normal_tol_deg + 1.0);
  POSEDB_ASSIGN_OR_RETURN(p.match_tol_deg, args.GetDouble("match-tol-deg", match_default));
  POSEDB_ASSIGN_OR_RETURN(p.cluster_deg, args.GetDouble("cluster-deg", p.cluster_deg));
  const core::Status valid = physics::ValidateDropParams(p);
  if (!valid.ok()) {
    // Name the command-line option, not the field.
    std::string option = valid.reason();
    std::replace(option.begin(), option.end(), '_', '-');
    return core::InvalidArgumentError(valid.reason(), "--" + option + ": " + valid.message());
  }
  return p;
}

void PrintTable(const std::string& path, const geometry::PartAnalysis& a,
                const physics::DropResult& r) {
  const physics::DropParams& p = r.params;
  std::printf("%s: %zu hull vertices, %zu computed poses\n", path.c_str(), a.hull.vertices.size(),
              r.poses.size());
  std::printf("%d drops from %g mm, restitution %g, friction %g, seed %llu\n\n", r.drops,
              p.height_mm, p.restitution, p.friction, static_cast<unsigned long long>(p.seed));
  std::printf(
      "  pose  normal                    count   frequency  95%% interval      "
      "probability  quasi-static\n");
  for (const physics::PoseCount& c : r.poses) {
    std::printf("  %4d  (%6.3f, %6.3f, %6.3f)  %6d  %-9.4f  [%.4f, %.4f]  %-11.4f  %.4f\n",
                c.pose_index, c.normal_M.x(), c.normal_M.y(), c.normal_M.z(), c.count, c.frequency,
                c.ci95_lo, c.ci95_hi, c.probability, c.probability_quasi_static);
  }
  if (!r.unmatched.empty()) {
    std::printf("\nlanded in poses that were not computed (Type II):\n");
    for (const physics::UnmatchedCluster& u : r.unmatched) {
      std::printf("     -  (%6.3f, %6.3f, %6.3f)  %6d  %-9.4f  [%.4f, %.4f]  spread %.1f deg\n",
                  u.normal_M.x(), u.normal_M.y(), u.normal_M.z(), u.count, u.frequency, u.ci95_lo,
                  u.ci95_hi, u.spread_deg);
    }
  }
  std::printf(
      "\ncomputed %zu, seen %d, Type I %d, Type II %d, TV distance %.4f (quasi-static %.4f)\n",
      r.poses.size(), r.poses_seen, r.type_i, r.type_ii, r.tv_distance, r.tv_distance_quasi_static);
  std::printf(
      "at rest %d (%d still rolling, %d wobbling), not at rest %d; mean simulated "
      "time %.2f s\n",
      r.at_rest, r.rolling, r.wobbling, r.not_at_rest, r.mean_simulated_s);
  std::printf("%.2f s (%.0f drops/s)\n", r.seconds, r.seconds > 0 ? r.drops / r.seconds : 0.0);
}

}  // namespace

int RunDropCommand(const std::vector<std::string>& raw_args) {
  const CommandArgs parsed = ParseCommandArgs(raw_args, Specs(), kHelp);
  if (!parsed.args) return parsed.exit_code;
  const ParsedArgs* args = &*parsed.args;
  if (args->positional().size() != 1) return UsageError("drop needs exactly one MESH file");
  if (args->Has("json") && args->Has("csv"))
    return UsageError("--json and --csv exclude each other");
  const std::string& path = args->positional()[0];
  const auto part_options = PartOptionsFrom(*args);
  if (!part_options.ok()) return UsageError(part_options.status().message());
  const auto load_options = LoadOptionsFrom(*args);
  if (!load_options.ok()) return UsageError(load_options.status().message());
  const auto params = DropParamsFrom(*args, *part_options);
  if (!params.ok()) return UsageError(params.status().message());
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto threads = args->GetInt("threads", cores);
  if (!threads.ok()) return UsageError(threads.status().message());
  if (*threads < 1 || *threads > 1024) return UsageError("--threads must be between 1 and 1024");
  const auto probability =
      api::ProbabilityOptionsFrom(args->Get("probability"), args->Get("protocol"));
  if (!probability.ok()) return UsageError(probability.status().message());
  physics::EstimateOptions estimate_options;
  estimate_options.threads = *threads;
  const auto budget = args->GetDouble("estimate-budget-s", estimate_options.budget_s);
  if (!budget.ok()) return UsageError(budget.status().message());
  estimate_options.budget_s = *budget;
  if (const core::Status valid = physics::ValidateEstimateOptions(estimate_options); !valid.ok()) {
    return UsageError(valid.message());
  }

  core::Stopwatch total;
  auto analysis = AnalyzeMeshFile(path, *load_options, *part_options);
  if (!analysis.ok()) return Failure(analysis.status().WithContext(path));
  // The poses as `posedb poses` gives them: the landing estimate (its own drops, seeded by the
  // protocol, not by --seed) and its order, unless quasi-static probabilities were asked for.
  if (probability->method == physics::ProbabilityMethod::kDrop) {
    const auto estimate =
        physics::EstimateLandingFrequencies(analysis->hull, analysis->mass, analysis->poses.poses,
                                            probability->protocol, estimate_options);
    if (!estimate.ok()) return Failure(estimate.status().WithContext(path));
    physics::ApplyLandingEstimate(*estimate, analysis->poses.poses);
  }
  physics::RunControl control;
  control.threads = *threads;
  const auto result =
      physics::RunDropTest(analysis->hull, analysis->mass, analysis->poses.poses, *params, control);
  if (!result.ok()) return Failure(result.status().WithContext(path));

  if (args->Has("csv")) {
    std::fputs(api::DropResultCsv(*result).c_str(), stdout);
  } else if (args->Has("json")) {
    nlohmann::json document = api::DropResultJson(*result);
    document["timing_ms"] = {{"total", total.ElapsedMs()}};
    std::printf("%s\n", api::JsonText(document, 2).c_str());
  } else {
    PrintTable(path, *analysis, *result);
  }
  return 0;
}

}  // namespace posedb::server
