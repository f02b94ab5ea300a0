#include "api/resource_json.h"

#include <ctime>

#include "core/logging.h"

namespace posedb::api {
namespace {

// Stored JSON text, parsed; `fallback` when there is none. Text that does not parse (a record
// from an older server, whose errors were written by hand) is not hidden behind the fallback:
// it is logged and shown as it is, as a JSON string (bytes that are not UTF-8 become U+FFFD
// when the response is written, api/json_text.h). `what` names the field for the log.
nlohmann::ordered_json ParsedOr(const std::string& text, nlohmann::ordered_json fallback,
                                const std::string& what) {
  if (text.empty()) return fallback;
  try {
    return nlohmann::ordered_json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    POSEDB_LOG(Warning) << what << ": the stored JSON does not parse, shown as text: " << e.what();
    return text;
  }
}

// A stored error ({"title", "detail", "reason"}); one that does not parse keeps its text as
// the detail, so that the error stays an error object (openapi.yaml ErrorSummary).
nlohmann::ordered_json ErrorOf(const std::string& error_json, const std::string& what) {
  nlohmann::ordered_json error = ParsedOr(error_json, nullptr, what);
  if (!error.is_string()) return error;
  return {{"title", "Error"}, {"detail", error}, {"reason", "unparsed_error"}};
}

}  // namespace

nlohmann::ordered_json TimeJson(storage::TimestampMs ms) {
  if (ms <= 0) return nullptr;
  const std::time_t seconds = static_cast<std::time_t>(ms / 1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>(ms % 1000));
  return std::string(text);
}

nlohmann::ordered_json ModelJson(const storage::ModelRecord& m) {
  const std::string self = "/v1/models/" + m.id;
  nlohmann::ordered_json json = {
      {"id", m.id},
      {"name", m.name},
      {"status", std::string(storage::ModelStatusName(m.status))},
      {"format", m.format},
      {"unit", m.unit},
      {"sha256", m.sha256},
      {"size_bytes", m.size_bytes},
      {"pose_count", m.pose_count},
      {"created_at", TimeJson(m.created_ms)},
      {"updated_at", TimeJson(m.updated_ms)},
      {"options", ParsedOr(m.options_json, nlohmann::ordered_json::object(), self + " options")},
      {"error", ErrorOf(m.error_json, self + " error")},
  };
  const nlohmann::ordered_json summary = ParsedOr(m.summary_json, nullptr, self + " summary");
  for (const char* key : {"mesh", "hull", "mass", "equilibria", "warnings", "landing_estimate"}) {
    json[key] = summary.is_object() && summary.contains(key) ? summary[key] : nullptr;
  }
  // What the poses' `probability` means: the stored options say (quasi-static where they
  // predate the landing estimate, as ModelOptionsFromJson reads them).
  const nlohmann::ordered_json& options = json["options"];
  const bool drop = options.is_object() && options.value("probability", "") == "drop";
  json["probability"] = drop ? "drop" : "quasi-static";
  json["protocol"] = drop && options.contains("protocol") ? options["protocol"] : nullptr;
  json["links"] = {{"self", self},
                   {"poses", self + "/poses"},
                   {"mesh", self + "/mesh"},
                   {"overview", self + "/overview.png"},
                   {"contact_sheet", self + "/contact-sheet.png"},
                   {"jobs", "/v1/jobs?model_id=" + m.id}};
  return json;
}

nlohmann::ordered_json JobJson(const storage::JobRecord& j) {
  const std::string self = "/v1/jobs/" + j.id;
  nlohmann::ordered_json error = ErrorOf(j.error_json, self + " error");
  // A retry in flight still shows the last attempt's error, for people watching it.
  return {
      {"id", j.id},
      {"type", std::string(storage::JobTypeName(j.type))},
      {"state", std::string(storage::JobStateName(j.state))},
      {"progress", j.progress},
      {"attempts", j.attempts},
      {"failures", j.failures},
      {"max_attempts", j.max_attempts},
      {"cancel_requested", j.cancel_requested},
      {"error", error},
      {"model_id",
       j.model_id.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(j.model_id)},
      {"params", ParsedOr(j.params_json, nlohmann::ordered_json::object(), self + " params")},
      {"result", ParsedOr(j.result_json, nullptr, self + " result")},
      {"created_at", TimeJson(j.created_ms)},
      {"started_at", TimeJson(j.started_ms)},
      {"finished_at", TimeJson(j.finished_ms)},
      {"links", {{"self", self}}},
  };
}

nlohmann::ordered_json PoseApiJson(const storage::PoseRecord& pose,
                                   const std::vector<storage::RenderRecord>& renders) {
  const std::string id = pose.model_id + "-p" + std::to_string(pose.index);
  nlohmann::ordered_json json = ParsedOr(pose.json, nlohmann::ordered_json::object(), id);
  nlohmann::ordered_json out = {{"id", id}, {"model_id", pose.model_id}};
  if (json.is_object()) {
    for (const auto& [key, value] : json.items()) out[key] = value;
    // Poses stored before the landing estimate: their probability is the quasi-static one.
    if (!out.contains("probability_quasi_static") && out.contains("probability")) {
      out["probability_quasi_static"] = out["probability"];
      out["probability_ci95"] = {out["probability"], out["probability"]};
    }
  } else {
    out["json"] = json;  // text that did not parse
  }
  const std::string base =
      "/v1/models/" + pose.model_id + "/poses/" + std::to_string(pose.index) + "/image.png?kind=";
  nlohmann::ordered_json images = nlohmann::ordered_json::object();
  for (const storage::RenderRecord& r : renders) {
    if (r.pose_index != pose.index) continue;
    images[r.kind] = base + r.kind;
    out["render"] = {{"width", r.width},
                     {"height", r.height},
                     {"px_per_mm", r.px_per_mm},
                     {"origin_px", {r.origin_u, r.origin_v}}};
  }
  out["images"] = images;
  return out;
}

}  // namespace posedb::api
