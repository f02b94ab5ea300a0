#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/http_util.h"
#include "api/resource_json.h"
#include "api/routes.h"
#include "jobs/job_context.h"

namespace posedb::api {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

void InstallJobRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Get(
      "/v1/jobs", Wrap("/v1/jobs", [&ctx](const Request& req, Response& res) {
        POSEDB_ASSIGN_OR_RETURN(const int limit, IntParam(req, "limit", 50, 1, 500));
        POSEDB_ASSIGN_OR_RETURN(const int offset, IntParam(req, "offset", 0, 0, 1 << 30));
        const std::string model_id = Param(req, "model_id").value_or("");
        POSEDB_ASSIGN_OR_RETURN(const auto jobs, ctx.store.ListJobs({limit, offset}, model_id));
        Json list = Json::array();
        for (const auto& job : jobs) list.push_back(JobJson(job));
        ReplyJson(res, 200, {{"jobs", list}, {"limit", limit}, {"offset", offset}});
        return core::OkStatus();
      }));
  http.Get(R"(/v1/jobs/([A-Za-z0-9_]+))",
           Wrap("/v1/jobs/{id}", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto job, ctx.store.GetJob(req.matches[1]));
             ReplyJson(res, 200, JobJson(job));
             return core::OkStatus();
           }));
  http.Delete(R"(/v1/jobs/([A-Za-z0-9_]+))",
              Wrap("/v1/jobs/{id}", [&ctx](const Request& req, Response& res) {
                POSEDB_ASSIGN_OR_RETURN(const auto job,
                                        ctx.store.CancelJob(req.matches[1], jobs::WallClockMs()));
                ReplyJson(res, 200, JobJson(job));
                return core::OkStatus();
              }));
}

}  // namespace posedb::api
