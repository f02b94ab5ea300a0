#include "api/api_server.h"

#include <sys/socket.h>

#include <chrono>
#include <set>

#include "api/httplib_include.h"
#include <nlohmann/json.hpp>

#include "api/http_util.h"
#include "api/match_service.h"
#include "api/problem.h"
#include "api/routes.h"
#include "core/logging.h"

namespace posedb::api {

using httplib::Request;
using httplib::Response;

class ApiServer::Impl {
 public:
  Impl(storage::Store& store, ApiOptions options, ApiHooks hooks, Metrics& metrics)
      : options_(std::move(options)),
        hooks_(std::move(hooks)),
        metrics_(metrics),
        auth_(store, options_.auth),
        context_{store, metrics_, options_, hooks_, auth_} {
    Configure();
    InstallSystemRoutes(http, context_);
    InstallModelRoutes(http, context_);
    InstallJobRoutes(http, context_);
    InstallDropRoutes(http, context_);
    InstallKeyRoutes(http, context_);
    auto match = std::make_shared<MatchService>(store, MatchServiceOptionsFromEnv());
    InstallCameraRoutes(http, context_, match);
    InstallMatchRoutes(http, context_, match);
  }

  HttpServer http;

 private:
  void Configure() {
    const int threads = options_.threads;
    http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
    // Without TCP_NODELAY every keep-alive response waits ~40 ms for a delayed ACK.
    http.set_tcp_nodelay(true);
    http.set_read_timeout(options_.read_timeout_s, 0);
    http.set_write_timeout(options_.write_timeout_s, 0);
    http.set_keep_alive_timeout(options_.keep_alive_timeout_s);
    http.set_keep_alive_max_count(static_cast<size_t>(options_.keep_alive_max_requests));
    // Multipart framing rides on top of the file itself.
    http.set_payload_max_length(options_.max_upload_bytes + (1 << 16));

    http.set_pre_routing_handler([this](const Request& req, Response& res) {
      CurrentRequest().start = std::chrono::steady_clock::now();
      CurrentRequest().route = "unmatched";
      CurrentRequest().principal = Principal{};
      const bool pass = Screen(req, res) && Admit(req, res);
      if (!pass && BodyPending(req)) res.set_header("Connection", "close");
      return pass ? httplib::Server::HandlerResponse::Unhandled
                  : httplib::Server::HandlerResponse::Handled;
    });
    // A client that asks before sending its body (curl does for large uploads) hears a refusal
    // before it sends a byte of it; otherwise it would learn of the 413 or 401 only after
    // writing the whole body, or from a reset connection.
    http.set_expect_100_continue_handler([this](const Request& req, Response& res) {
      CurrentRequest().start = std::chrono::steady_clock::now();
      CurrentRequest().route = "unmatched";
      CurrentRequest().principal = Principal{};
      // The pre-routing handler screens and admits the request again when the body has come;
      // only then is a rate-limit token taken.
      if (Screen(req, res) && Admit(req, res, /*take_token=*/false)) return 100;
      res.set_header("Connection", "close");
      return res.status;
    });
    http.set_error_handler([](const Request& req, Response& res) {
      if (!res.body.empty()) return;
      std::string detail;
      if (res.status == 404) detail = "no resource at " + req.path;
      if (res.status == 405) detail = req.method + " is not allowed on " + req.path;
      if (res.status == 413) {
        detail = "the request body is larger than the server accepts";
        res.set_header("Connection", "close");
      }
      if (res.status == 400) detail = "the request could not be parsed";
      ReplyProblem(res, MakeProblem(res.status, "http_" + std::to_string(res.status), detail));
    });
    http.set_exception_handler([](const Request& req, Response& res, std::exception_ptr error) {
      const std::string id = RandomHex(8);
      std::string what = "unknown exception";
      try {
        if (error) std::rethrow_exception(error);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      POSEDB_LOG(Error) << "error " << id << " in " << req.method << " " << req.path << ": "
                        << what;
      Problem problem = MakeProblem(500, "internal", "an internal error occurred; quote error id " +
                                                         id + " when reporting it");
      problem.extra["error_id"] = id;
      ReplyProblem(res, problem);
    });
    http.set_logger([this](const Request& req, const Response& res) {
      // A request httplib could not parse never reached the pre-routing handler: it has no
      // start time of its own, and its method and path are whatever bytes came.
      RequestScope& scope = CurrentRequest();
      const bool screened = scope.start != std::chrono::steady_clock::time_point{};
      const double seconds =
          screened ? std::chrono::duration<double>(std::chrono::steady_clock::now() - scope.start).count()
                   : 0.0;
      metrics_.ObserveRequest(screened ? scope.route : "unparsed", req.method, res.status, seconds);
      POSEDB_LOG(Info) << LogSafe(req.method) << " " << LogSafe(req.path) << " " << res.status
                       << " " << static_cast<int>(seconds * 1e6) / 1000.0 << "ms "
                       << res.body.size() << "B " << req.remote_addr;
      scope.start = {};
    });
  }

  // Request text as it may go into a log line: control bytes and non-ASCII as \xHH (no forged
  // lines, no terminal escapes), at most 256 characters.
  static std::string LogSafe(std::string_view text) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out;
    for (const char c : text.substr(0, 256)) {
      const auto byte = static_cast<unsigned char>(c);
      if (byte >= 0x20 && byte < 0x7f && byte != '\\') {
        out += c;
      } else {
        out += {'\\', 'x', kHex[byte >> 4], kHex[byte & 15]};
      }
    }
    if (text.size() > 256) out += "...";
    return out;
  }

  static bool BodyPending(const Request& req) {
    return req.has_header("Transfer-Encoding") ||
           (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0");
  }

  // The largest body a route takes, and whether it may come chunked (uploads and frames do;
  // small JSON bodies must say their length).
  std::pair<std::size_t, bool> BodyLimit(const Request& req) const {
    if (req.method == "POST" && req.path == "/v1/models") return {options_.max_upload_bytes, true};
    if (req.path == "/v1/match" || req.path.ends_with("/calibrate") ||
        req.path.ends_with("/background")) {
      return {std::size_t{64} << 20, true};
    }
    return {std::size_t{1} << 20, false};
  }

  // The request firewall, before any body is read: refuses what could desynchronise a
  // keep-alive connection, oversize headers and bodies, and what the API does not do.
  // Returns false when it answered.
  bool Screen(const Request& req, Response& res) const {
    auto refuse = [&res](int status, const char* reason, std::string detail) {
      ReplyProblem(res, MakeProblem(status, reason, std::move(detail)));
      return false;
    };
    if (req.target.size() > 4096) return refuse(414, "uri_too_long", "the request target is too long");
    if (req.headers.size() > 64) return refuse(431, "too_many_headers", "more than 64 header fields");
    for (const auto& [name, value] : req.headers) {
      if (name.size() + value.size() > 8192) {
        return refuse(431, "header_too_large", "header " + name + " is too large");
      }
    }
    static const std::set<std::string> kMethods = {"GET", "HEAD", "POST", "PUT", "DELETE",
                                                   "OPTIONS"};
    if (!kMethods.count(req.method)) {
      return refuse(405, "method_not_allowed", req.method + " is not a method this API knows");
    }
    const bool bodiless = req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS";
    if (bodiless && BodyPending(req)) {
      return refuse(400, "body_not_allowed", req.method + " requests carry no body");
    }
    if (req.has_header("Range")) {
      return refuse(416, "range_not_supported", "Range requests are not supported");
    }
    if (!bodiless && req.has_header("Content-Encoding") &&
        req.get_header_value("Content-Encoding") != "identity") {
      return refuse(415, "content_encoding",
                    "compressed request bodies are not accepted; send the file as it is");
    }
    const auto [limit, chunked_ok] = BodyLimit(req);
    if (req.has_header("Transfer-Encoding") && !chunked_ok) {
      return refuse(411, "length_required", "this route needs a Content-Length, not chunks");
    }
    if (req.has_header("Content-Length")) {
      const std::string text = req.get_header_value("Content-Length");
      char* end = nullptr;
      const unsigned long long length = std::strtoull(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0') return refuse(400, "bad_length", "Content-Length is not a number");
      if (length > limit) {
        return refuse(413, "body_too_large",
                      "the body is larger than the " + std::to_string(limit >> 10) +
                          " KiB this route accepts");
      }
    }
    return true;
  }

  // Authentication, authorisation by role, and the key's rate limit. Returns false when it
  // answered (401, 403 or 429).
  bool Admit(const Request& req, Response& res, bool take_token = true) {
    if (!auth_.enabled()) return true;
    const bool is_public = req.path == "/healthz" || req.path == "/" || req.path == "/openapi.yaml";
    if (is_public) return true;
    auto principal = auth_.Authenticate(req.get_header_value("Authorization"));
    if (!principal.ok()) {
      if (principal.status().reason() == "unauthenticated") {
        res.set_header("WWW-Authenticate", "Bearer realm=\"posedb\"");
      }
      ReplyStatus(res, principal.status());
      return false;
    }
    const Role needed = RequiredRole(req);
    if (principal->role < needed) {
      ReplyProblem(res, MakeProblem(403, "forbidden",
                                    "a " + std::string(RoleName(principal->role)) +
                                        " key may not " + req.method + " " + req.path +
                                        "; it needs the " + std::string(RoleName(needed)) +
                                        " role"));
      return false;
    }
    int retry_after_s = 1;
    const core::Status admitted =
        take_token ? auth_.Admit(*principal, &retry_after_s) : core::OkStatus();
    if (!admitted.ok()) {
      res.set_header("Retry-After", std::to_string(retry_after_s));
      ReplyStatus(res, admitted);
      return false;
    }
    CurrentRequest().principal = *principal;
    return true;
  }

  // Cameras read and match; engineers change data; admins manage keys.
  static Role RequiredRole(const Request& req) {
    if (req.path.starts_with("/v1/keys")) return Role::kAdmin;
    if (req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS") return Role::kCamera;
    if (req.method == "POST" && req.path == "/v1/match") return Role::kCamera;
    return Role::kEngineer;
  }

  const ApiOptions options_;
  const ApiHooks hooks_;
  Metrics& metrics_;
  Authenticator auth_;
  RouteContext context_;
};

ApiServer::ApiServer(storage::Store& store, ApiOptions options, ApiHooks hooks)
    : options_(options), impl_(std::make_unique<Impl>(store, std::move(options), std::move(hooks),
                                                      metrics_)) {}

ApiServer::~ApiServer() = default;

core::Status ApiServer::Bind() {
  HttpServer& http = impl_->http;
  if (options_.port == 0) {
    port_ = http.bind_to_any_port(options_.bind);
  } else {
    port_ = http.bind_to_port(options_.bind, options_.port) ? options_.port : -1;
  }
  if (port_ <= 0) {
    return core::UnavailableError("bind", "cannot listen on " + options_.bind + ":" +
                                              std::to_string(options_.port) +
                                              " (address in use, or not allowed)");
  }
  if (::listen(http.listening_socket(), options_.listen_backlog) != 0) {
    POSEDB_LOG(Warning) << "could not raise the listen backlog to " << options_.listen_backlog;
  }
  return core::OkStatus();
}

bool ApiServer::Serve() { return impl_->http.listen_after_bind(); }

void ApiServer::Stop() { impl_->http.stop(); }

}  // namespace posedb::api
