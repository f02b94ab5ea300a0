#include "api/http_util.h"

#include "api/json_text.h"
#include "api/shed_queue.h"

namespace posedb::api {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

RequestScope& CurrentRequest() {
  thread_local RequestScope scope;
  return scope;
}

void ReplyJson(Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(JsonText(body), "application/json");
}

void ReplyProblem(Response& res, const Problem& problem) {
  res.status = problem.status;
  res.set_content(ProblemBody(problem), std::string(kProblemJson));
}

void ReplyStatus(Response& res, const core::Status& status) {
  ReplyProblem(res, ProblemFor(status));
}

std::optional<std::string> Param(const Request& req, const std::string& name) {
  if (!req.has_param(name)) return std::nullopt;
  return req.get_param_value(name);
}

core::Result<int> IntParam(const Request& req, const std::string& name, int fallback, int lo,
                           int hi) {
  const auto text = Param(req, name);
  if (!text) return fallback;
  char* end = nullptr;
  const long value = std::strtol(text->c_str(), &end, 10);
  if (text->empty() || *end != '\0' || value < lo || value > hi) {
    return core::InvalidArgumentError(name, "query parameter '" + name +
                                                "' must be an integer from " + std::to_string(lo) +
                                                " to " + std::to_string(hi));
  }
  return static_cast<int>(value);
}

namespace {

// Strong ETag validation: 304 when the client already has these bytes.
bool Validated(const Request& req, Response& res, const std::string& sha256,
               const char* cache_control) {
  const std::string etag = "\"" + sha256 + "\"";
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", cache_control);
  const std::string wanted = req.get_header_value("If-None-Match");
  if (!wanted.empty() && (wanted == etag || wanted == "*")) {
    res.status = 304;
    return true;
  }
  return false;
}

}  // namespace

// A named resource (a pose's picture, a model's mesh) may name other bytes later: clients
// revalidate every time, and Content-Location points at the bytes' immutable address.
bool NotModified(const Request& req, Response& res, const std::string& sha256) {
  res.set_header("Content-Location", "/v1/blobs/" + sha256);
  return Validated(req, res, sha256, "no-cache");
}

bool NotModifiedImmutable(const Request& req, Response& res, const std::string& sha256) {
  return Validated(req, res, sha256, "public, max-age=31536000, immutable");
}

void ReplyOverloaded(httplib::Response& res) {
  CurrentRequest().route = "shed";
  ReplyProblem(res,
               MakeProblem(503, "overloaded",
                           "the server has no thread free for this connection; retry in a moment"));
  res.set_header("Retry-After", "1");
  res.set_header("Connection", "close");
}

void DrainBody(const httplib::ContentReader& reader) {
  reader([](const char*, size_t) { return true; });
}

httplib::Server::Handler Wrap(std::string route_label, StatusHandler handler) {
  return [route_label = std::move(route_label), handler = std::move(handler)](const Request& req,
                                                                              Response& res) {
    if (ShedThisConnection()) return ReplyOverloaded(res);
    CurrentRequest().route = route_label;
    const core::Status status = handler(req, res);
    if (!status.ok()) ReplyStatus(res, status);
  };
}

}  // namespace posedb::api
