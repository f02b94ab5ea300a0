#include "api/drop_json.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "api/pose_json.h"

namespace posedb::api {
namespace {

nlohmann::json NullIfEmpty(std::string_view text) {
  return text.empty() ? nlohmann::json(nullptr) : nlohmann::json(std::string(text));
}

nlohmann::json Interval(double lo, double hi) { return nlohmann::json::array({lo, hi}); }

// "%.6g", and never "-0".
std::string Number(double value) {
  if (std::abs(value) < 1e-12) value = 0;
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

core::Status FieldError(const std::string& field, const std::string& what) {
  return core::InvalidArgumentError(field, field + " " + what);
}

core::Status ReadNumber(const nlohmann::json& body, const char* field, double& out) {
  const auto it = body.find(field);
  if (it == body.end()) return core::OkStatus();
  if (!it->is_number()) return FieldError(field, "must be a number");
  out = it->get<double>();
  return core::OkStatus();
}

}  // namespace

nlohmann::json DropParamsJson(const physics::DropParams& params) {
  return {
      {"drops", params.drops},
      {"height_mm", params.height_mm},
      {"restitution", params.restitution},
      {"friction", params.friction},
      {"seed", params.seed},
      {"max_spin_rad_s", params.max_spin_rad_s},
      {"horizontal_speed_mm_s", params.horizontal_speed_mm_s},
      {"match_tol_deg", params.match_tol_deg},
      {"cluster_deg", params.cluster_deg},
  };
}

core::Result<physics::DropParams> DropParamsFromJson(const nlohmann::json& body) {
  if (!body.is_object()) {
    return core::InvalidArgumentError("body", "drop parameters must be a JSON object");
  }
  static const std::set<std::string, std::less<>> kFields = {
      "drops",         "height_mm",   "restitution",           "friction", "seed", "max_spin_rad_s",
      "match_tol_deg", "cluster_deg", "horizontal_speed_mm_s",
  };
  for (const auto& item : body.items()) {
    if (kFields.find(item.key()) == kFields.end()) {
      return core::InvalidArgumentError("unknown_field",
                                        "unknown drop parameter \"" + item.key() + "\"");
    }
  }
  physics::DropParams params;
  if (const auto it = body.find("drops"); it != body.end()) {
    if (!it->is_number_integer()) return FieldError("drops", "must be an integer");
    const auto drops = it->get<long long>();
    if (drops < 1 || drops > physics::kMaxDrops) {
      return FieldError("drops", "must be between 1 and " + std::to_string(physics::kMaxDrops));
    }
    params.drops = static_cast<int>(drops);
  }
  if (const auto it = body.find("seed"); it != body.end()) {
    if (!it->is_number_unsigned()) return FieldError("seed", "must be a non-negative integer");
    params.seed = it->get<std::uint64_t>();
  }
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "height_mm", params.height_mm));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "restitution", params.restitution));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "friction", params.friction));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "max_spin_rad_s", params.max_spin_rad_s));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "horizontal_speed_mm_s", params.horizontal_speed_mm_s));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "match_tol_deg", params.match_tol_deg));
  POSEDB_RETURN_IF_ERROR(ReadNumber(body, "cluster_deg", params.cluster_deg));
  POSEDB_RETURN_IF_ERROR(physics::ValidateDropParams(params));
  return params;
}

nlohmann::json DropResultJson(const physics::DropResult& result, std::string_view id,
                              std::string_view model_id) {
  nlohmann::json poses = nlohmann::json::array();
  for (const physics::PoseCount& p : result.poses) {
    poses.push_back({
        {"pose_index", p.pose_index},
        {"normal", Vector3Json(p.normal_M)},
        {"count", p.count},
        {"frequency", p.frequency},
        {"ci95", Interval(p.ci95_lo, p.ci95_hi)},
        {"probability", p.probability},
        {"probability_quasi_static", p.probability_quasi_static},
    });
  }
  nlohmann::json unmatched = nlohmann::json::array();
  for (const physics::UnmatchedCluster& u : result.unmatched) {
    unmatched.push_back({
        {"normal", Vector3Json(u.normal_M)},
        {"count", u.count},
        {"frequency", u.frequency},
        {"ci95", Interval(u.ci95_lo, u.ci95_hi)},
        {"spread_deg", u.spread_deg},
    });
  }
  return {
      {"id", NullIfEmpty(id)},
      {"model_id", NullIfEmpty(model_id)},
      {"params", DropParamsJson(result.params)},
      {"drops", result.drops},
      {"at_rest", result.at_rest},
      {"not_at_rest", result.not_at_rest},
      {"moving", result.moving},
      {"rolling", result.rolling},
      {"wobbling", result.wobbling},
      {"poses", std::move(poses)},
      {"unmatched", std::move(unmatched)},
      {"poses_computed", result.poses.size()},
      {"poses_seen", result.poses_seen},
      {"type_i", result.type_i},
      {"type_ii", result.type_ii},
      {"tv_distance", result.tv_distance},
      {"tv_distance_quasi_static", result.tv_distance_quasi_static},
      {"mean_simulated_s", result.mean_simulated_s},
      {"mean_steps", result.mean_steps},
      {"seconds", result.seconds},
  };
}

std::string DropResultCsv(const physics::DropResult& result) {
  return DropResultCsv(DropResultJson(result));
}

std::string DropResultCsv(const nlohmann::json& result) {
  std::string csv =
      "kind,pose_index,normal_x,normal_y,normal_z,count,frequency,ci95_lo,ci95_hi,"
      "probability\r\n";
  auto number = [](const nlohmann::json& value) {
    return Number(value.is_number() ? value.get<double>() : 0.0);
  };
  auto row = [&](const char* kind, const std::string& index, const nlohmann::json& entry,
                 double probability) {
    const nlohmann::json& n = entry.value("normal", nlohmann::json::array({0, 0, 0}));
    const nlohmann::json& ci = entry.value("ci95", nlohmann::json::array({0, 0}));
    csv += std::string(kind) + "," + index + "," + number(n.at(0)) + "," + number(n.at(1)) + "," +
           number(n.at(2)) + "," + std::to_string(entry.value("count", 0)) + "," +
           number(entry.value("frequency", nlohmann::json(0))) + "," + number(ci.at(0)) + "," +
           number(ci.at(1)) + "," + Number(probability) + "\r\n";
  };
  for (const nlohmann::json& pose : result.value("poses", nlohmann::json::array())) {
    row("pose", std::to_string(pose.value("pose_index", 0)), pose, pose.value("probability", 0.0));
  }
  for (const nlohmann::json& cluster : result.value("unmatched", nlohmann::json::array())) {
    row("unmatched", "", cluster, 0.0);
  }
  return csv;
}

}  // namespace posedb::api
