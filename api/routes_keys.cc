#include <nlohmann/json.hpp>

#include "api/auth.h"
#include "api/http_util.h"
#include "api/httplib_include.h"
#include "api/resource_json.h"
#include "api/routes.h"
#include "core/sha256.h"
#include "jobs/job_context.h"

// API keys, for admins: list, make (the key is shown once), revoke.
namespace posedb::api {
namespace {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

Json KeyJson(const storage::ApiKeyRecord& key) {
  return {{"id", key.id},
          {"name", key.name},
          {"role", key.role},
          {"prefix", key.prefix},
          {"created_at", TimeJson(key.created_ms)},
          {"revoked_at", TimeJson(key.revoked_ms)}};
}

}  // namespace

// Makes a key with `role` and `name` in the store; returns the record and the key itself.
core::Result<std::pair<storage::ApiKeyRecord, std::string>> MakeApiKey(storage::Store& store,
                                                                       Role role,
                                                                       std::string name) {
  const std::string key = GenerateApiKey();
  storage::ApiKeyRecord record;
  record.id = storage::NewId("k");
  record.name = std::move(name);
  record.role = std::string(RoleName(role));
  record.key_sha256 = core::Sha256Hex(key);
  record.prefix = key.substr(0, 10);
  record.created_ms = jobs::WallClockMs();
  POSEDB_RETURN_IF_ERROR(store.CreateApiKey(record));
  return std::make_pair(std::move(record), key);
}

void InstallKeyRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Get("/v1/keys", Wrap("/v1/keys", [&ctx](const Request&, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto keys, ctx.store.ListApiKeys());
             Json list = Json::array();
             for (const auto& key : keys) list.push_back(KeyJson(key));
             ReplyJson(res, 200, {{"keys", list}});
             return core::OkStatus();
           }));
  http.Post("/v1/keys", Wrap("/v1/keys", [&ctx](const Request& req, Response& res) {
              Json body;
              try {
                body = Json::parse(req.body.empty() ? std::string("{}") : req.body);
              } catch (const nlohmann::json::exception&) {
                return core::InvalidArgumentError("body", "the body must be a JSON object");
              }
              if (!body.is_object()) {
                return core::InvalidArgumentError("body", "the body must be a JSON object");
              }
              POSEDB_ASSIGN_OR_RETURN(const Role role,
                                      ParseRole(body.value("role", std::string("camera"))));
              POSEDB_ASSIGN_OR_RETURN(
                  auto made, MakeApiKey(ctx.store, role, body.value("name", std::string())));
              Json json = KeyJson(made.first);
              json["key"] = made.second;
              ReplyJson(res, 201, json);
              return core::OkStatus();
            }));
  http.Delete(R"(/v1/keys/([A-Za-z0-9_]+))",
              Wrap("/v1/keys/{id}", [&ctx](const Request& req, Response& res) {
                POSEDB_RETURN_IF_ERROR(ctx.store.RevokeApiKey(req.matches[1], jobs::WallClockMs()));
                res.status = 204;
                return core::OkStatus();
              }));
}

}  // namespace posedb::api
