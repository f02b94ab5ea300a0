#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/embedded.h"
#include "api/http_util.h"
#include "api/routes.h"

namespace posedb::api {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

void InstallSystemRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Get("/healthz", Wrap("/healthz", [&ctx](const Request&, Response& res) {
             const auto counts = ctx.store.CountJobs();
             Json body = {{"status", counts.ok() ? "ok" : "degraded"},
                          {"database", counts.ok() ? "ok" : counts.status().message()},
                          {"workers", ctx.hooks.workers},
                          {"busy_workers", ctx.hooks.busy_workers ? ctx.hooks.busy_workers() : 0},
                          {"tls", ctx.options.tls != nullptr},
                          // Plain HTTP that other machines can reach: keys travel in clear.
                          {"plaintext_exposed",
                           ctx.options.tls == nullptr && !IsLoopbackAddress(ctx.options.bind)}};
             if (counts.ok())
               body["queue"] = {{"queued", counts->queued}, {"running", counts->running}};
             ReplyJson(res, counts.ok() ? 200 : 503, body);
             return core::OkStatus();
           }));
  http.Get("/metrics", Wrap("/metrics", [&ctx](const Request&, Response& res) {
             std::vector<Metrics::Gauge> gauges;
             if (const auto counts = ctx.store.CountJobs(); counts.ok()) {
               gauges.push_back({"posedb_jobs",
                                 "Jobs in the database, by state.",
                                 {{"state=\"queued\"", counts->queued},
                                  {"state=\"running\"", counts->running},
                                  {"state=\"succeeded\"", counts->succeeded},
                                  {"state=\"failed\"", counts->failed},
                                  {"state=\"canceled\"", counts->canceled}}});
               gauges.push_back(
                   {"posedb_queue_depth", "Jobs waiting for a worker.", {{"", counts->queued}}});
             }
             gauges.push_back({"posedb_workers_busy",
                               "Workers running a job.",
                               {{"", ctx.hooks.busy_workers ? ctx.hooks.busy_workers() : 0}}});
             res.set_content(ctx.metrics.Render(gauges), "text/plain; version=0.0.4");
             return core::OkStatus();
           }));
  http.Get("/openapi.yaml", Wrap("/openapi.yaml", [](const Request&, Response& res) {
             res.set_content(std::string(embedded::OpenApiYaml()), "application/yaml");
             return core::OkStatus();
           }));
  http.Get("/", Wrap("/", [](const Request&, Response& res) {
             res.set_content(std::string(embedded::DashboardHtml()), "text/html; charset=utf-8");
             return core::OkStatus();
           }));
}

}  // namespace posedb::api
