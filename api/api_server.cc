#include "api/api_server.h"

#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/connection.h"
#include "api/http_util.h"
#include "api/problem.h"
#include "api/request_framing.h"
#include "api/routes.h"
#include "api/shed_queue.h"
#include "core/logging.h"
#include "core/random.h"
#include "matching/match_service.h"

namespace posedb::api {

using httplib::Request;
using httplib::Response;

class ApiServer::Impl {
 public:
  Impl(storage::Store& store, ApiOptions options, ApiHooks hooks, Metrics& metrics,
       storage::ChangeEvents& changes)
      : options_(std::move(options)),
        hooks_(std::move(hooks)),
        metrics_(metrics),
        auth_(store, options_.auth),
        context_{store, metrics_, options_, hooks_, auth_, changes},
        crowding_(std::make_shared<Crowding>()),
        http_(Limits(options_), options_.tls, crowding_),
        http(http_) {
    // Before Configure: the firewall's frame limit is the match service's. It listens to the
    // changes the routes and the server's jobs publish.
    match_ = std::make_shared<matching::MatchService>(store, matching::MatchServiceOptionsFromEnv(),
                                                      &changes);
    Configure();
    InstallSystemRoutes(http, context_);
    InstallModelRoutes(http, context_);
    InstallJobRoutes(http, context_);
    InstallDropRoutes(http, context_);
    InstallKeyRoutes(http, context_);
    InstallCameraRoutes(http, context_);
    InstallMatchRoutes(http, context_, match_);
  }

  HttpServer& server() { return http_; }

 private:
  static ConnectionLimits Limits(const ApiOptions& options) {
    ConnectionLimits limits;
    limits.head_timeout = std::chrono::milliseconds(options.head_timeout_ms);
    limits.read_timeout = std::chrono::seconds(options.read_timeout_s);
    limits.write_timeout = std::chrono::seconds(options.write_timeout_s);
    limits.keep_alive_timeout = std::chrono::seconds(options.keep_alive_timeout_s);
    limits.keep_alive_max_requests = static_cast<std::size_t>(options.keep_alive_max_requests);
    limits.min_body_rate = options.min_body_rate;
    limits.body_grace = std::chrono::milliseconds(options.body_grace_ms);
    limits.max_per_client = options.max_connections_per_client;
    return limits;
  }

  void Configure() {
    const auto threads = static_cast<std::size_t>(options_.threads);
    const auto waiting = static_cast<std::size_t>(options_.max_waiting_connections);
    http.new_task_queue = [threads, waiting, crowding = crowding_] {
      return new SheddingTaskQueue(threads, waiting, /*shedders=*/8, crowding);
    };
    // Without TCP_NODELAY every keep-alive response waits ~40 ms for a delayed ACK.
    http.set_tcp_nodelay(true);
    http.set_read_timeout(options_.read_timeout_s, 0);
    http.set_write_timeout(options_.write_timeout_s, 0);
    http.set_keep_alive_timeout(options_.keep_alive_timeout_s);
    http.set_keep_alive_max_count(static_cast<size_t>(options_.keep_alive_max_requests));
    // httplib's own cap, above every route's (BodyLimit): multipart framing rides on top of an
    // upload.
    http.set_payload_max_length(
        std::max(options_.max_upload_bytes + (1 << 16), match_->options().max_frame_bytes));

    http.set_pre_routing_handler([this](const Request& req, Response& res) {
      BodyStarts();
      CurrentRequest().start = std::chrono::steady_clock::now();
      CurrentRequest().route = "unmatched";
      CurrentRequest().principal = Principal{};
      // A refused connection's body is read by its route and dropped (http_util.h Wrap), so
      // that the client can read the 503 rather than lose it to a reset.
      if (ShedThisConnection() && !BodyPending(req)) return Shed(res);
      const bool pass = Screen(req, res) && Admit(req, res);
      if (!pass && BodyPending(req)) {
        res.set_header("Connection", "close");
        BodyLeftUnread();
      }
      return pass ? httplib::Server::HandlerResponse::Unhandled
                  : httplib::Server::HandlerResponse::Handled;
    });
    // A client that asks before sending its body (curl does for large uploads) hears a refusal
    // before it sends a byte of it; otherwise it would learn of the 413 or 401 only after
    // writing the whole body, or from a reset connection.
    http.set_expect_100_continue_handler([this](const Request& req, Response& res) {
      BodyStarts();
      CurrentRequest().start = std::chrono::steady_clock::now();
      CurrentRequest().route = "unmatched";
      CurrentRequest().principal = Principal{};
      if (ShedThisConnection()) {
        Shed(res);
        return res.status;
      }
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
      const std::string id = core::RandomHex(8);
      std::string what = "unknown exception";
      try {
        if (error) std::rethrow_exception(error);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      POSEDB_LOG(Error) << "error " << id << " in " << req.method << " " << req.path << ": "
                        << what;
      Problem problem =
          MakeProblem(500, "internal",
                      "an internal error occurred; quote error id " + id + " when reporting it");
      problem.extra["error_id"] = id;
      ReplyProblem(res, problem);
    });
    http.set_logger([this](const Request& req, const Response& res) {
      // A request httplib could not parse never reached the pre-routing handler: it has no
      // start time of its own, and its method and path are whatever bytes came. Where it
      // ended is unknown, so nothing after it on the connection is read, as after a refusal
      // that closes.
      RequestScope& scope = CurrentRequest();
      const bool screened = scope.start != std::chrono::steady_clock::time_point{};
      if (!screened || res.get_header_value("Connection") == "close") CloseAfterResponse();
      const double seconds =
          screened ? std::chrono::duration<double>(std::chrono::steady_clock::now() - scope.start)
                         .count()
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
  // small JSON bodies must say their length). Camera frames take the match service's limit
  // (POSEDB_MATCH_MAX_FRAME_MB), which POST /v1/match also applies to chunked bodies.
  std::pair<std::size_t, bool> BodyLimit(const Request& req) const {
    if (req.method == "POST" && req.path == "/v1/models") return {options_.max_upload_bytes, true};
    if (req.path == "/v1/match" || req.path.ends_with("/calibrate") ||
        req.path.ends_with("/background")) {
      return {match_->options().max_frame_bytes, true};
    }
    return {std::size_t{1} << 20, false};
  }

  // A connection that came when every HTTP thread was busy and the wait list full
  // (shed_queue.h): refused at once and closed, body unread.
  static httplib::Server::HandlerResponse Shed(Response& res) {
    ReplyOverloaded(res);
    return httplib::Server::HandlerResponse::Handled;
  }

  // The request firewall, before any body is read: refuses what could desynchronise a
  // keep-alive connection, oversize headers and bodies, and what the API does not do.
  // Returns false when it answered.
  bool Screen(const Request& req, Response& res) const {
    auto refuse = [&res](int status, const char* reason, std::string detail) {
      ReplyProblem(res, MakeProblem(status, reason, std::move(detail)));
      return false;
    };
    if (req.target.size() > 4096)
      return refuse(414, "uri_too_long", "the request target is too long");
    if (req.headers.size() > 64)
      return refuse(431, "too_many_headers", "more than 64 header fields");
    for (const auto& [name, value] : req.headers) {
      if (name.size() + value.size() > 8192) {
        return refuse(431, "header_too_large", "header " + name + " is too large");
      }
    }
    if (auto framing = CheckFraming(req)) {
      return refuse(framing->status, framing->reason, std::move(framing->detail));
    }
    static const std::set<std::string> kMethods = {"GET", "HEAD",   "POST",
                                                   "PUT", "DELETE", "OPTIONS"};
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
      // CheckFraming has made sure it is digits only.
      const unsigned long long length =
          std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10);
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
    // The Authorization header when there is one, else the dashboard's cookie.
    const std::optional<std::string> cookie_key =
        req.has_header("Authorization") ? std::nullopt : KeyCookie(req);
    const bool by_cookie = cookie_key.has_value();
    auto principal = by_cookie ? auth_.AuthenticateKey(*cookie_key)
                               : auth_.Authenticate(req.get_header_value("Authorization"));
    if (!principal.ok()) {
      if (principal.status().code() == core::StatusCode::kUnauthenticated) {
        res.set_header("WWW-Authenticate", "Bearer realm=\"posedb\"");
      }
      ReplyStatus(res, principal.status());
      return false;
    }
    // Cross-site request forgery: a browser attaches the cookie to requests that other sites'
    // pages make, so a cookie alone does not show that the dashboard sent the request. The
    // dashboard sets it SameSite=Strict; as a second line (older browsers, same-site
    // subdomains), a cookie-authenticated request that changes data must not carry another
    // origin. Browsers send Origin with every cross-origin POST, PUT and DELETE and pages
    // cannot forge it; without Origin it is no cross-origin browser request (curl, scripts).
    // A key in the Authorization header needs no check: no other page can make a browser
    // send it.
    const bool safe_method = req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS";
    if (by_cookie && !safe_method && req.has_header("Origin") && !SameOrigin(req)) {
      ReplyProblem(res, MakeProblem(403, "cross_site",
                                    "a request that changes data, authenticated by the " +
                                        std::string(kKeyCookie) +
                                        " cookie, must come from this server's own pages, not "
                                        "from " +
                                        LogSafe(req.get_header_value("Origin"))));
      return false;
    }
    const Role needed = RequiredRole(req);
    if (principal->role < needed) {
      ReplyProblem(res,
                   MakeProblem(403, "forbidden",
                               "a " + std::string(RoleName(principal->role)) + " key may not " +
                                   req.method + " " + req.path + "; it needs the " +
                                   std::string(RoleName(needed)) + " role"));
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

  // The API key in the kKeyCookie cookie, over all Cookie header fields (HTTP/2 proxies may
  // split them, RFC 9113 section 8.2.3).
  static std::optional<std::string> KeyCookie(const Request& req) {
    const std::size_t count = req.get_header_value_count("Cookie");
    for (std::size_t i = 0; i < count; ++i) {
      auto value = CookieValue(req.get_header_value("Cookie", i), kKeyCookie);
      if (value) return value;
    }
    return std::nullopt;
  }

  // Whether the Origin header names the host the request was sent to: https when the server
  // speaks TLS itself (--tls-cert) or sits behind a TLS proxy that keeps the Host header.
  static bool SameOrigin(const Request& req) {
    const std::string origin = ToLower(req.get_header_value("Origin"));
    const std::string host = ToLower(req.get_header_value("Host"));
    return !host.empty() && (origin == "http://" + host || origin == "https://" + host);
  }

  static std::string ToLower(std::string text) {
    for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return text;
  }

  // Cameras read and match; engineers change data; admins manage keys.
  static Role RequiredRole(const Request& req) {
    if (req.path.starts_with("/v1/keys")) return Role::kAdmin;
    if (req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS")
      return Role::kCamera;
    if (req.method == "POST" && req.path == "/v1/match") return Role::kCamera;
    return Role::kEngineer;
  }

  const ApiOptions options_;
  const ApiHooks hooks_;
  Metrics& metrics_;
  Authenticator auth_;
  RouteContext context_;
  std::shared_ptr<Crowding> crowding_;
  HttpServer http_;

 public:
  httplib::Server& http;  // http_, as the routes know it

 private:
  std::shared_ptr<matching::MatchService> match_;
};

bool IsLoopbackAddress(std::string_view bind) {
  return bind == "127.0.0.1" || bind == "::1" || bind == "localhost";
}

ApiServer::ApiServer(storage::Store& store, ApiOptions options, ApiHooks hooks)
    : options_(options),
      impl_(std::make_unique<Impl>(store, std::move(options), std::move(hooks), metrics_,
                                   changes_)) {}

ApiServer::~ApiServer() = default;

core::Status ApiServer::Bind() {
  HttpServer& http = impl_->server();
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

bool ApiServer::Serve() { return impl_->server().Serve(); }

void ApiServer::Stop() { impl_->server().Stop(); }

}  // namespace posedb::api
