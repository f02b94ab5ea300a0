#include "api/api_server.h"

#include <sys/socket.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <random>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api/embedded.h"
#include "api/model_options.h"
#include "api/problem.h"
#include "api/resource_json.h"
#include "core/logging.h"
#include "core/sha256.h"
#include "jobs/job_context.h"

namespace posedb::api {
namespace {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

// cpp-httplib keeps its listening socket protected; the backlog it passes to listen(2) is a
// compile-time 5 in Debian's build, so posedb calls listen(2) again with its own.
class HttpServer : public httplib::Server {
 public:
  int listening_socket() const { return svr_sock_; }
};

// Per-request bookkeeping: the worker thread serves one request at a time.
struct RequestScope {
  std::chrono::steady_clock::time_point start;
  std::string route = "unmatched";
};
thread_local RequestScope t_request;

void ReplyJson(Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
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
    return core::InvalidArgumentError(name, "query parameter '" + name + "' must be an integer from " +
                                                std::to_string(lo) + " to " + std::to_string(hi));
  }
  return static_cast<int>(value);
}

std::string RandomHex(int bytes) {
  thread_local std::random_device device;
  std::string hex;
  static constexpr char kHex[] = "0123456789abcdef";
  for (int i = 0; i < bytes; ++i) {
    const unsigned value = device() & 0xff;
    hex += kHex[value >> 4];
    hex += kHex[value & 0xf];
  }
  return hex;
}

// Strong ETag validation: 304 when the client already has these bytes.
bool NotModified(const Request& req, Response& res, const std::string& sha256) {
  const std::string etag = "\"" + sha256 + "\"";
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", "no-cache");
  const std::string wanted = req.get_header_value("If-None-Match");
  if (!wanted.empty() && (wanted == etag || wanted == "*")) {
    res.status = 304;
    return true;
  }
  return false;
}

std::string SanitizedName(std::string name) {
  std::string out;
  for (char c : name) {
    if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f) out += c;
  }
  if (out.size() > 200) out.resize(200);
  return out.empty() ? "part" : out;
}

std::string StemOf(const std::string& filename) {
  const size_t slash = filename.find_last_of("/\\");
  std::string base = slash == std::string::npos ? filename : filename.substr(slash + 1);
  const size_t dot = base.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? base : base.substr(0, dot);
}

std::string ExtensionOf(const std::string& filename) {
  const size_t dot = filename.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = filename.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// An upload's bytes, read with a size limit whatever the transfer encoding.
struct UploadBody {
  std::string bytes;
  std::string filename;  // from a multipart part, when there is one
  bool too_large = false;
  bool missing_file_part = false;
};

UploadBody ReadUpload(const Request& req, const httplib::ContentReader& reader, std::size_t limit) {
  UploadBody upload;
  if (req.is_multipart_form_data()) {
    std::string part;
    bool seen_file = false;
    reader(
        [&](const httplib::MultipartFormData& header) {
          part = header.name;
          if (part == "file") {
            seen_file = true;
            upload.filename = header.filename;
          }
          return true;
        },
        [&](const char* data, size_t size) {
          if (part != "file") return true;
          if (upload.bytes.size() + size > limit) {
            upload.too_large = true;
            return false;
          }
          upload.bytes.append(data, size);
          return true;
        });
    upload.missing_file_part = !seen_file && !upload.too_large;
  } else {
    reader([&](const char* data, size_t size) {
      if (upload.bytes.size() + size > limit) {
        upload.too_large = true;
        return false;
      }
      upload.bytes.append(data, size);
      return true;
    });
  }
  return upload;
}

std::string ContentTypeOf(const std::string& format) {
  if (format == "stl") return "model/stl";
  if (format == "obj") return "model/obj";
  if (format == "gltf") return "model/gltf+json";
  if (format == "glb") return "model/gltf-binary";
  if (format == "3mf") return "model/3mf";
  return "application/octet-stream";
}

}  // namespace

class ApiServer::Impl {
 public:
  Impl(storage::Store& store, ApiOptions options, ApiHooks hooks, Metrics& metrics)
      : store_(store), options_(std::move(options)), hooks_(std::move(hooks)), metrics_(metrics) {
    Configure();
    InstallSystemRoutes();
    InstallModelRoutes();
    InstallJobRoutes();
  }

  HttpServer http;

 private:
  using Handler = std::function<core::Status(const Request&, Response&)>;

  // Every handler runs through here: route label for metrics, Status to problem+json.
  httplib::Server::Handler Wrap(std::string label, Handler handler) {
    return [label = std::move(label), handler = std::move(handler)](const Request& req,
                                                                    Response& res) {
      t_request.route = label;
      const core::Status status = handler(req, res);
      if (!status.ok()) ReplyStatus(res, status);
    };
  }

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
      t_request.start = std::chrono::steady_clock::now();
      t_request.route = "unmatched";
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
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t_request.start).count();
      metrics_.ObserveRequest(t_request.route, req.method, res.status, seconds);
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

  void InstallSystemRoutes() {
    http.Get("/healthz", Wrap("/healthz", [this](const Request&, Response& res) {
               const auto counts = store_.CountJobs();
               Json body = {{"status", counts.ok() ? "ok" : "degraded"},
                            {"database", counts.ok() ? "ok" : counts.status().message()},
                            {"workers", hooks_.workers},
                            {"busy_workers", hooks_.busy_workers ? hooks_.busy_workers() : 0}};
               if (counts.ok()) body["queue"] = {{"queued", counts->queued}, {"running", counts->running}};
               ReplyJson(res, counts.ok() ? 200 : 503, body);
               return core::OkStatus();
             }));
    http.Get("/metrics", Wrap("/metrics", [this](const Request&, Response& res) {
               std::vector<Metrics::Gauge> gauges;
               if (const auto counts = store_.CountJobs(); counts.ok()) {
                 gauges.push_back({"posedb_jobs", "Jobs in the database, by state.",
                                   {{"state=\"queued\"", counts->queued},
                                    {"state=\"running\"", counts->running},
                                    {"state=\"succeeded\"", counts->succeeded},
                                    {"state=\"failed\"", counts->failed},
                                    {"state=\"canceled\"", counts->canceled}}});
                 gauges.push_back({"posedb_queue_depth", "Jobs waiting for a worker.",
                                   {{"", counts->queued}}});
               }
               gauges.push_back({"posedb_workers_busy", "Workers running a job.",
                                 {{"", hooks_.busy_workers ? hooks_.busy_workers() : 0}}});
               res.set_content(metrics_.Render(gauges), "text/plain; version=0.0.4");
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

  void InstallModelRoutes() {
    http.Post("/v1/models",
              [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
                t_request.route = "/v1/models";
                const core::Status status = HandleUpload(req, res, reader);
                if (!status.ok()) {
                  ReplyStatus(res, status);
                  // The body may not have been read to its end: never reuse this connection.
                  res.set_header("Connection", "close");
                }
              });
    http.Get("/v1/models", Wrap("/v1/models", [this](const Request& req, Response& res) {
               POSEDB_ASSIGN_OR_RETURN(const int limit, IntParam(req, "limit", 50, 1, 500));
               POSEDB_ASSIGN_OR_RETURN(const int offset, IntParam(req, "offset", 0, 0, 1 << 30));
               POSEDB_ASSIGN_OR_RETURN(const auto models, store_.ListModels({limit, offset}));
               POSEDB_ASSIGN_OR_RETURN(const int total, store_.CountModels());
               Json list = Json::array();
               for (const auto& m : models) list.push_back(ModelJson(m));
               const bool more = offset + static_cast<int>(models.size()) < total;
               ReplyJson(res, 200,
                         {{"models", list},
                          {"total", total},
                          {"limit", limit},
                          {"offset", offset},
                          {"next", more ? Json("/v1/models?limit=" + std::to_string(limit) +
                                               "&offset=" + std::to_string(offset + limit))
                                        : Json(nullptr)}});
               return core::OkStatus();
             }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+))",
             Wrap("/v1/models/{id}", [this](const Request& req, Response& res) {
               POSEDB_ASSIGN_OR_RETURN(const auto model, store_.GetModel(req.matches[1]));
               ReplyJson(res, 200, ModelJson(model));
               return core::OkStatus();
             }));
    http.Delete(R"(/v1/models/([A-Za-z0-9_]+))",
                Wrap("/v1/models/{id}", [this](const Request& req, Response& res) {
                  POSEDB_RETURN_IF_ERROR(store_.DeleteModel(req.matches[1]));
                  res.status = 204;
                  return core::OkStatus();
                }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/poses)",
             Wrap("/v1/models/{id}/poses", [this](const Request& req, Response& res) {
               const std::string id = req.matches[1];
               POSEDB_ASSIGN_OR_RETURN(const auto model, store_.GetModel(id));
               POSEDB_ASSIGN_OR_RETURN(const auto poses, store_.ListPoses(id));
               POSEDB_ASSIGN_OR_RETURN(const auto renders, store_.ListRenders(id));
               Json list = Json::array();
               for (const auto& pose : poses) list.push_back(PoseApiJson(pose, renders));
               ReplyJson(res, 200,
                         {{"model_id", id},
                          {"status", std::string(storage::ModelStatusName(model.status))},
                          {"poses", list}});
               return core::OkStatus();
             }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/poses/([0-9]{1,6}))",
             Wrap("/v1/models/{id}/poses/{index}", [this](const Request& req, Response& res) {
               const std::string id = req.matches[1];
               POSEDB_ASSIGN_OR_RETURN(const auto pose,
                                       store_.GetPose(id, std::stoi(req.matches[2])));
               POSEDB_ASSIGN_OR_RETURN(const auto renders, store_.ListRenders(id));
               ReplyJson(res, 200, PoseApiJson(pose, renders));
               return core::OkStatus();
             }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/poses/([0-9]{1,6})/image\.png)",
             Wrap("/v1/models/{id}/poses/{index}/image.png",
                  [this](const Request& req, Response& res) {
                    const std::string kind = Param(req, "kind").value_or("shaded");
                    if (kind != "shaded" && kind != "mask" && kind != "height") {
                      return core::InvalidArgumentError(
                          "kind", "query parameter 'kind' must be shaded, mask or height");
                    }
                    return Image(req, res, req.matches[1], std::stoi(req.matches[2]), kind);
                  }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/overview\.png)",
             Wrap("/v1/models/{id}/overview.png", [this](const Request& req, Response& res) {
               return Image(req, res, req.matches[1], -1, "overview");
             }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/contact-sheet\.png)",
             Wrap("/v1/models/{id}/contact-sheet.png", [this](const Request& req, Response& res) {
               return Image(req, res, req.matches[1], -1, "contact-sheet");
             }));
    http.Get(R"(/v1/models/([A-Za-z0-9_]+)/mesh)",
             Wrap("/v1/models/{id}/mesh", [this](const Request& req, Response& res) {
               const std::string id = req.matches[1];
               POSEDB_ASSIGN_OR_RETURN(const auto model, store_.GetModel(id));
               if (NotModified(req, res, model.sha256)) return core::OkStatus();
               POSEDB_ASSIGN_OR_RETURN(std::string bytes, store_.GetOriginal(id));
               res.set_header("Content-Disposition",
                              "attachment; filename=\"" + id + "." + model.format + "\"");
               res.set_content(std::move(bytes), ContentTypeOf(model.format));
               return core::OkStatus();
             }));
  }

  void InstallJobRoutes() {
    http.Get("/v1/jobs", Wrap("/v1/jobs", [this](const Request& req, Response& res) {
               POSEDB_ASSIGN_OR_RETURN(const int limit, IntParam(req, "limit", 50, 1, 500));
               POSEDB_ASSIGN_OR_RETURN(const int offset, IntParam(req, "offset", 0, 0, 1 << 30));
               const std::string model_id = Param(req, "model_id").value_or("");
               POSEDB_ASSIGN_OR_RETURN(const auto jobs, store_.ListJobs({limit, offset}, model_id));
               Json list = Json::array();
               for (const auto& job : jobs) list.push_back(JobJson(job));
               ReplyJson(res, 200, {{"jobs", list}, {"limit", limit}, {"offset", offset}});
               return core::OkStatus();
             }));
    http.Get(R"(/v1/jobs/([A-Za-z0-9_]+))",
             Wrap("/v1/jobs/{id}", [this](const Request& req, Response& res) {
               POSEDB_ASSIGN_OR_RETURN(const auto job, store_.GetJob(req.matches[1]));
               ReplyJson(res, 200, JobJson(job));
               return core::OkStatus();
             }));
    http.Delete(R"(/v1/jobs/([A-Za-z0-9_]+))",
                Wrap("/v1/jobs/{id}", [this](const Request& req, Response& res) {
                  POSEDB_ASSIGN_OR_RETURN(const auto job,
                                          store_.CancelJob(req.matches[1], jobs::WallClockMs()));
                  ReplyJson(res, 200, JobJson(job));
                  return core::OkStatus();
                }));
  }

  core::Status Image(const Request& req, Response& res, const std::string& model_id,
                     int pose_index, const std::string& kind) {
    POSEDB_ASSIGN_OR_RETURN(storage::RenderRecord render,
                            store_.GetRender(model_id, pose_index, kind));
    if (NotModified(req, res, render.sha256)) return core::OkStatus();
    res.set_header("X-Px-Per-Mm", std::to_string(render.px_per_mm));
    res.set_header("X-Origin-Px",
                   std::to_string(render.origin_u) + "," + std::to_string(render.origin_v));
    res.set_content(std::move(render.png), "image/png");
    return core::OkStatus();
  }

  core::Status HandleUpload(const Request& req, Response& res, const httplib::ContentReader& reader) {
    // The body is read before anything is judged, so a rejected upload leaves nothing unread
    // on a keep-alive connection (except one too large, whose connection is then closed).
    UploadBody upload = ReadUpload(req, reader, options_.max_upload_bytes);
    if (upload.too_large) {
      return core::ResourceExhaustedError(
          "upload_too_large", "the upload is larger than " +
                                  std::to_string(options_.max_upload_bytes >> 20) + " MiB");
    }
    if (upload.missing_file_part) {
      return core::InvalidArgumentError("file",
                                        "a multipart upload needs the mesh in a part named 'file'");
    }
    const ParamLookup lookup = [&req](const std::string& name) { return Param(req, name); };
    POSEDB_ASSIGN_OR_RETURN(jobs::ModelOptions options, ModelOptionsFromParams(lookup));
    if (options.load.format_hint.empty() && !upload.filename.empty()) {
      options.load.format_hint = ExtensionOf(upload.filename);
    }
    // Parse now, in the sandbox, so a bad file is a 4xx here and never stored.
    POSEDB_ASSIGN_OR_RETURN(const geometry::LoadedMesh checked,
                            jobs::LoadMeshIsolated(upload.bytes, options.load, options_.sandbox));
    const storage::TimestampMs now = jobs::WallClockMs();
    storage::NewModel in;
    in.model.id = storage::NewId("m");
    in.model.name = SanitizedName(Param(req, "name").value_or(
        upload.filename.empty() ? std::string("part") : StemOf(upload.filename)));
    in.model.format = checked.report.format;
    in.model.unit = std::string(geometry::LengthUnitName(options.load.unit));
    in.model.options_json = ModelOptionsJson(options);
    in.model.sha256 = core::Sha256Hex(upload.bytes);
    in.model.size_bytes = static_cast<std::int64_t>(upload.bytes.size());
    in.model.created_ms = now;
    in.original = std::move(upload.bytes);
    in.job.id = storage::NewId("j");
    in.job.type = storage::JobType::kPoses;
    in.job.model_id = in.model.id;
    in.job.max_attempts = 3;
    in.job.created_ms = now;
    POSEDB_ASSIGN_OR_RETURN(const storage::CreatedModel created, store_.CreateModel(in));
    if (created.created && hooks_.job_queued) hooks_.job_queued();
    const int status = created.created ? 202 : 200;
    res.set_header("Location", created.created ? "/v1/jobs/" + created.job.id
                                               : "/v1/models/" + created.model.id);
    ReplyJson(res, status,
              {{"model", ModelJson(created.model)},
               {"job", JobJson(created.job)},
               {"created", created.created}});
    return core::OkStatus();
  }

  storage::Store& store_;
  const ApiOptions options_;
  const ApiHooks hooks_;
  Metrics& metrics_;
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
