#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/drop_json.h"
#include "api/http_util.h"
#include "api/json_text.h"
#include "api/resource_json.h"
#include "api/routes.h"
#include "jobs/drops_job.h"
#include "jobs/job_context.h"

// Drop tests: queued on a ready model, read back as JSON, CSV and the landing map.
namespace posedb::api {
namespace {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

// Unfinished drop jobs one model may have; more would let one client fill the queue with
// hours of simulation.
constexpr int kMaxPendingDropJobs = 4;

std::string DropPath(const std::string& id) { return "/v1/drops/" + id; }

Json DropLinks(const storage::DropRunRecord& run) {
  return {{"self", DropPath(run.id)},
          {"csv", DropPath(run.id) + ".csv"},
          {"landing", DropPath(run.id) + "/landing.png"},
          {"model", "/v1/models/" + run.model_id},
          {"job", "/v1/jobs/" + run.job_id}};
}

// The stored result document with the run's job, time and links added.
Json DropRunJson(const storage::DropRunRecord& run) {
  Json json = Json::parse(run.result_json, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object()) json = Json::object();
  json["id"] = run.id;
  json["model_id"] = run.model_id;
  json["job_id"] = run.job_id;
  json["created_at"] = TimeJson(run.created_ms);
  json["links"] = DropLinks(run);
  return json;
}

// A run as listed: the figures without the per-pose tables.
Json DropRunSummaryJson(const storage::DropRunRecord& run) {
  const Json params = Json::parse(run.params_json, nullptr, /*allow_exceptions=*/false);
  return {{"id", run.id},           {"model_id", run.model_id},
          {"job_id", run.job_id},   {"params", params.is_discarded() ? Json::object() : params},
          {"drops", run.drops},     {"type_i", run.type_i},
          {"type_ii", run.type_ii}, {"tv_distance", run.tv_distance},
          {"seconds", run.seconds}, {"created_at", TimeJson(run.created_ms)},
          {"links", DropLinks(run)}};
}

core::Result<physics::DropParams> ParamsFromBody(const Request& req) {
  if (req.body.empty()) return physics::DropParams{};
  const nlohmann::json body = nlohmann::json::parse(req.body, nullptr, /*allow_exceptions=*/false);
  if (body.is_discarded()) {
    return core::InvalidArgumentError("body", "the drop parameters are not valid JSON");
  }
  return DropParamsFromJson(body);
}

core::Status CheckCanQueue(RouteContext& ctx, const storage::ModelRecord& model) {
  if (model.status != storage::ModelStatus::kReady) {
    return core::FailedPreconditionError(
        "model_not_ready", "model " + model.id + " is " +
                               std::string(storage::ModelStatusName(model.status)) +
                               "; a drop test needs its poses, so wait until it is ready");
  }
  POSEDB_ASSIGN_OR_RETURN(const auto jobs, ctx.store.ListJobs({500, 0}, model.id));
  int pending = 0;
  for (const storage::JobRecord& job : jobs) {
    pending += job.type == storage::JobType::kDrops && !storage::IsFinal(job.state);
  }
  if (pending >= kMaxPendingDropJobs) {
    return core::FailedPreconditionError(
        "drop_jobs_pending", "model " + model.id + " already has " + std::to_string(pending) +
                                 " unfinished drop tests; wait for one or cancel it");
  }
  return core::OkStatus();
}

core::Status QueueDrops(RouteContext& ctx, const Request& req, Response& res) {
  POSEDB_ASSIGN_OR_RETURN(const storage::ModelRecord model, ctx.store.GetModel(req.matches[1]));
  POSEDB_ASSIGN_OR_RETURN(const physics::DropParams params, ParamsFromBody(req));
  POSEDB_RETURN_IF_ERROR(CheckCanQueue(ctx, model));
  storage::JobRecord job;
  job.id = storage::NewId("j");
  job.type = storage::JobType::kDrops;
  job.model_id = model.id;
  job.max_attempts = 3;
  job.params_json = JsonText(DropParamsJson(params));
  job.created_ms = jobs::WallClockMs();
  POSEDB_ASSIGN_OR_RETURN(const storage::JobRecord queued, ctx.store.EnqueueJob(job));
  if (ctx.hooks.job_queued) ctx.hooks.job_queued();
  res.set_header("Location", "/v1/jobs/" + queued.id);
  ReplyJson(res, 202, {{"job", JobJson(queued)}});
  return core::OkStatus();
}

core::Status LandingImage(RouteContext& ctx, const Request& req, Response& res) {
  POSEDB_ASSIGN_OR_RETURN(const storage::DropRunRecord run, ctx.store.GetDropRun(req.matches[1]));
  POSEDB_ASSIGN_OR_RETURN(storage::RenderRecord render,
                          ctx.store.GetRender(run.model_id, -1, jobs::LandingRenderKind(run.id)));
  if (NotModified(req, res, render.sha256)) return core::OkStatus();
  res.set_content(std::move(render.png), "image/png");
  return core::OkStatus();
}

}  // namespace

void InstallDropRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Post(R"(/v1/models/([A-Za-z0-9_]+)/drops)",
            Wrap("/v1/models/{id}/drops",
                 [&ctx](const Request& req, Response& res) { return QueueDrops(ctx, req, res); }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/drops)",
           Wrap("/v1/models/{id}/drops", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto model, ctx.store.GetModel(req.matches[1]));
             POSEDB_ASSIGN_OR_RETURN(const auto runs, ctx.store.ListDropRuns(model.id));
             Json list = Json::array();
             for (const auto& run : runs) list.push_back(DropRunSummaryJson(run));
             ReplyJson(res, 200, {{"model_id", model.id}, {"drops", list}});
             return core::OkStatus();
           }));
  http.Get(R"(/v1/drops/([A-Za-z0-9_]+))",
           Wrap("/v1/drops/{id}", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto run, ctx.store.GetDropRun(req.matches[1]));
             ReplyJson(res, 200, DropRunJson(run));
             return core::OkStatus();
           }));
  http.Get(R"(/v1/drops/([A-Za-z0-9_]+)\.csv)",
           Wrap("/v1/drops/{id}.csv", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto run, ctx.store.GetDropRun(req.matches[1]));
             const nlohmann::json result =
                 nlohmann::json::parse(run.result_json, nullptr, /*allow_exceptions=*/false);
             if (result.is_discarded()) {
               return core::DataLossError("drop_result", "the stored drop result is not JSON");
             }
             res.set_header("Content-Disposition", "attachment; filename=\"" + run.id + ".csv\"");
             res.set_content(DropResultCsv(result), "text/csv; charset=utf-8; header=present");
             return core::OkStatus();
           }));
  http.Get(R"(/v1/drops/([A-Za-z0-9_]+)/landing\.png)",
           Wrap("/v1/drops/{id}/landing.png",
                [&ctx](const Request& req, Response& res) { return LandingImage(ctx, req, res); }));
}

}  // namespace posedb::api
