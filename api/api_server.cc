#include "api/api_server.h"

#include <sys/socket.h>

#include <chrono>

#include "api/httplib_include.h"
#include <nlohmann/json.hpp>

#include "api/http_util.h"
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
        context_{store, metrics_, options_, hooks_} {
    Configure();
    InstallSystemRoutes(http, context_);
    InstallModelRoutes(http, context_);
    InstallJobRoutes(http, context_);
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

    http.set_pre_routing_handler([](const Request& req, Response& res) {
      CurrentRequest().start = std::chrono::steady_clock::now();
      CurrentRequest().route = "unmatched";
      return Screen(req, res) ? httplib::Server::HandlerResponse::Unhandled
                              : httplib::Server::HandlerResponse::Handled;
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
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - CurrentRequest().start).count();
      metrics_.ObserveRequest(CurrentRequest().route, req.method, res.status, seconds);
      POSEDB_LOG(Info) << req.method << " " << req.path << " " << res.status << " "
                       << static_cast<int>(seconds * 1e6) / 1000.0 << "ms " << res.body.size()
                       << "B " << req.remote_addr;
    });
  }

  // Refuses requests that could desynchronise a keep-alive connection or ask for what the API
  // does not do. Returns false when it answered.
  static bool Screen(const Request& req, Response& res) {
    const bool bodiless = req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS";
    const bool has_body = req.has_header("Transfer-Encoding") ||
                          (req.has_header("Content-Length") &&
                           req.get_header_value("Content-Length") != "0");
    if (bodiless && has_body) {
      res.set_header("Connection", "close");
      ReplyProblem(res, MakeProblem(400, "body_not_allowed",
                                    req.method + " requests carry no body"));
      return false;
    }
    if (req.has_header("Range")) {
      ReplyProblem(res, MakeProblem(416, "range_not_supported", "Range requests are not supported"));
      return false;
    }
    if (req.method == "POST" && req.has_header("Content-Encoding")) {
      res.set_header("Connection", "close");
      ReplyProblem(res, MakeProblem(415, "content_encoding",
                                    "compressed request bodies are not accepted; send the file as it is"));
      return false;
    }
    return true;
  }

  const ApiOptions options_;
  const ApiHooks hooks_;
  Metrics& metrics_;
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
