#include <cctype>
#include <cmath>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/http_util.h"
#include "api/model_options.h"
#include "api/resource_json.h"
#include "api/routes.h"
#include "api/shed_queue.h"
#include "core/sha256.h"
#include "core/utf8.h"
#include "jobs/job_context.h"
#include "jobs/mesh_parse_sandbox.h"

// Models, their poses, pictures and original files.
namespace posedb::api {
namespace {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

std::string SanitizedName(std::string name) {
  std::string out;
  for (char c : name) {
    if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f) out += c;
  }
  out.resize(core::Utf8Prefix(out, 200).size());  // whole characters only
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

// Past the limit, up to this much more is read and dropped before the connection is closed:
// a server that closes with unread bytes resets the connection, and the client may lose the
// 413 that was already sent. Beyond it, the connection is cut.
constexpr std::size_t kDrainBytes = std::size_t{16} << 20;

UploadBody ReadUpload(const Request& req, const httplib::ContentReader& reader, std::size_t limit) {
  UploadBody upload;
  std::size_t dropped = 0;
  auto keep = [&](const char* data, size_t size) {
    if (!upload.too_large && upload.bytes.size() + size <= limit) {
      upload.bytes.append(data, size);
      return true;
    }
    if (!upload.too_large) {
      upload.too_large = true;
      upload.bytes.clear();
      upload.bytes.shrink_to_fit();
    }
    dropped += size;
    return dropped <= kDrainBytes;
  };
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
        [&](const char* data, size_t size) { return part != "file" || keep(data, size); });
    upload.missing_file_part = !seen_file && !upload.too_large;
  } else {
    reader(keep);
  }
  return upload;
}

// The model's unit for a CAD file that names one: mm, cm, m or in where it is one of them, else
// the file's own name for it.
std::string FileUnitName(const geometry::BrepReport& brep) {
  for (const geometry::LengthUnit unit :
       {geometry::LengthUnit::kMillimetre, geometry::LengthUnit::kCentimetre,
        geometry::LengthUnit::kMetre, geometry::LengthUnit::kInch}) {
    if (std::abs(geometry::MillimetresPerUnit(unit) / brep.mm_per_file_unit - 1) < 1e-9) {
      return std::string(geometry::LengthUnitName(unit));
    }
  }
  std::string name;
  for (char c : brep.file_unit)
    name += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

std::string ContentTypeOf(const std::string& format) {
  if (format == "stl") return "model/stl";
  if (format == "obj") return "model/obj";
  if (format == "gltf") return "model/gltf+json";
  if (format == "glb") return "model/gltf-binary";
  if (format == "3mf") return "model/3mf";
  if (format == "step") return "model/step";
  if (format == "iges") return "model/iges";
  return "application/octet-stream";
}

core::Status Image(RouteContext& ctx, const Request& req, Response& res,
                   const std::string& model_id, int pose_index, const std::string& kind) {
  POSEDB_ASSIGN_OR_RETURN(storage::RenderRecord render,
                          ctx.store.GetRender(model_id, pose_index, kind));
  if (NotModified(req, res, render.sha256)) return core::OkStatus();
  res.set_header("X-Px-Per-Mm", std::to_string(render.px_per_mm));
  res.set_header("X-Origin-Px",
                 std::to_string(render.origin_u) + "," + std::to_string(render.origin_v));
  res.set_content(std::move(render.png), "image/png");
  return core::OkStatus();
}

// Content-addressed bytes: an upload, a PNG or a match index, by the SHA-256 that models and
// pictures list. Only PNGs say what they are; the rest is served as octets.
core::Status Blob(RouteContext& ctx, const Request& req, Response& res, const std::string& sha256) {
  POSEDB_ASSIGN_OR_RETURN(std::string bytes, ctx.store.GetBlob(sha256));
  if (NotModifiedImmutable(req, res, sha256)) return core::OkStatus();
  const bool png = bytes.starts_with("\x89PNG\r\n\x1a\n");
  res.set_content(std::move(bytes), png ? "image/png" : "application/octet-stream");
  return core::OkStatus();
}

core::Status HandleUpload(RouteContext& ctx, const Request& req, Response& res,
                          const httplib::ContentReader& reader) {
  // The body is read before anything is judged, so a rejected upload leaves nothing unread
  // on a keep-alive connection (except one too large, whose connection is then closed).
  UploadBody upload = ReadUpload(req, reader, ctx.options.max_upload_bytes);
  if (upload.too_large) {
    return core::ResourceExhaustedError(
        "upload_too_large",
        "the upload is larger than " + std::to_string(ctx.options.max_upload_bytes >> 20) + " MiB");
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
                          jobs::LoadMeshIsolated(upload.bytes, options.load, ctx.options.sandbox));
  const storage::TimestampMs now = jobs::WallClockMs();
  storage::NewModel in;
  in.model.id = storage::NewId("m");
  in.model.name = SanitizedName(
      Param(req, "name")
          .value_or(upload.filename.empty() ? std::string("part") : StemOf(upload.filename)));
  in.model.format = checked.report.format;
  in.model.unit = std::string(geometry::LengthUnitName(options.load.unit));
  if (checked.brep) {
    // A CAD file's own unit is the model's; the user's applies only to a file without one.
    if (checked.brep->mm_per_file_unit > 0) in.model.unit = FileUnitName(*checked.brep);
  } else {
    options.load.unit_given = false;  // meaningless for meshes: kept out of their options
  }
  in.model.options_json = ModelOptionsJson(options);
  in.model.sha256 = core::Sha256Hex(upload.bytes);
  in.model.size_bytes = static_cast<std::int64_t>(upload.bytes.size());
  in.model.created_ms = now;
  in.model.owner_key_id = CurrentRequest().principal.key_id;
  in.original = std::move(upload.bytes);
  in.job.id = storage::NewId("j");
  in.job.type = storage::JobType::kPoses;
  in.job.model_id = in.model.id;
  in.job.max_attempts = 5;
  in.job.created_ms = now;
  POSEDB_ASSIGN_OR_RETURN(const storage::CreatedModel created, ctx.store.CreateModel(in));
  if (created.created && ctx.hooks.job_queued) ctx.hooks.job_queued();
  const int status = created.created ? 202 : 200;
  res.set_header("Location",
                 created.created ? "/v1/jobs/" + created.job.id : "/v1/models/" + created.model.id);
  ReplyJson(res, status,
            {{"model", ModelJson(created.model)},
             {"job", JobJson(created.job)},
             {"created", created.created}});
  return core::OkStatus();
}

}  // namespace

void InstallModelRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Post("/v1/models",
            [&ctx](const Request& req, Response& res, const httplib::ContentReader& reader) {
              if (ShedThisConnection()) {
                DrainBody(reader);
                return ReplyOverloaded(res);
              }
              CurrentRequest().route = "/v1/models";
              const core::Status status = HandleUpload(ctx, req, res, reader);
              if (!status.ok()) {
                ReplyStatus(res, status);
                // The body may not have been read to its end: never reuse this connection.
                res.set_header("Connection", "close");
              }
            });
  http.Get("/v1/models", Wrap("/v1/models", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const int limit, IntParam(req, "limit", 50, 1, 500));
             POSEDB_ASSIGN_OR_RETURN(const int offset, IntParam(req, "offset", 0, 0, 1 << 30));
             POSEDB_ASSIGN_OR_RETURN(const auto models, ctx.store.ListModels({limit, offset}));
             POSEDB_ASSIGN_OR_RETURN(const int total, ctx.store.CountModels());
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
           Wrap("/v1/models/{id}", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto model, ctx.store.GetModel(req.matches[1]));
             ReplyJson(res, 200, ModelJson(model));
             return core::OkStatus();
           }));
  http.Delete(R"(/v1/models/([A-Za-z0-9_]+))",
              Wrap("/v1/models/{id}", [&ctx](const Request& req, Response& res) {
                const Principal& caller = CurrentRequest().principal;
                if (caller.role != Role::kAdmin) {
                  POSEDB_ASSIGN_OR_RETURN(const auto model, ctx.store.GetModel(req.matches[1]));
                  if (model.owner_key_id != caller.key_id) {
                    return core::PermissionDeniedError(
                        "forbidden", "engineers may delete only the models they uploaded");
                  }
                }
                POSEDB_RETURN_IF_ERROR(ctx.store.DeleteModel(req.matches[1]));
                ctx.changes.ModelChanged(req.matches[1]);
                res.status = 204;
                return core::OkStatus();
              }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/poses)",
           Wrap("/v1/models/{id}/poses", [&ctx](const Request& req, Response& res) {
             const std::string id = req.matches[1];
             POSEDB_ASSIGN_OR_RETURN(const auto model, ctx.store.GetModel(id));
             POSEDB_ASSIGN_OR_RETURN(const auto poses, ctx.store.ListPoses(id));
             POSEDB_ASSIGN_OR_RETURN(const auto renders, ctx.store.ListRenders(id));
             Json list = Json::array();
             for (const auto& pose : poses) list.push_back(PoseApiJson(pose, renders));
             ReplyJson(res, 200,
                       {{"model_id", id},
                        {"status", std::string(storage::ModelStatusName(model.status))},
                        {"poses", list}});
             return core::OkStatus();
           }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/poses/([0-9]{1,6}))",
           Wrap("/v1/models/{id}/poses/{index}", [&ctx](const Request& req, Response& res) {
             const std::string id = req.matches[1];
             POSEDB_ASSIGN_OR_RETURN(const auto pose,
                                     ctx.store.GetPose(id, std::stoi(req.matches[2])));
             POSEDB_ASSIGN_OR_RETURN(const auto renders, ctx.store.ListRenders(id));
             ReplyJson(res, 200, PoseApiJson(pose, renders));
             return core::OkStatus();
           }));
  http.Get(
      R"(/v1/models/([A-Za-z0-9_]+)/poses/([0-9]{1,6})/image\.png)",
      Wrap("/v1/models/{id}/poses/{index}/image.png", [&ctx](const Request& req, Response& res) {
        const std::string kind = Param(req, "kind").value_or("shaded");
        if (kind != "shaded" && kind != "mask" && kind != "height" && kind != "bottom" &&
            kind != "gap-low" && kind != "gap-high") {
          return core::InvalidArgumentError(
              "kind",
              "query parameter 'kind' must be shaded, mask, height, bottom, gap-low or gap-high");
        }
        return Image(ctx, req, res, req.matches[1], std::stoi(req.matches[2]), kind);
      }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/overview\.png)",
           Wrap("/v1/models/{id}/overview.png", [&ctx](const Request& req, Response& res) {
             return Image(ctx, req, res, req.matches[1], -1, "overview");
           }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/contact-sheet\.png)",
           Wrap("/v1/models/{id}/contact-sheet.png", [&ctx](const Request& req, Response& res) {
             return Image(ctx, req, res, req.matches[1], -1, "contact-sheet");
           }));
  http.Get(R"(/v1/blobs/([0-9a-f]{64}))",
           Wrap("/v1/blobs/{sha256}", [&ctx](const Request& req, Response& res) {
             return Blob(ctx, req, res, req.matches[1]);
           }));
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/mesh)",
           Wrap("/v1/models/{id}/mesh", [&ctx](const Request& req, Response& res) {
             const std::string id = req.matches[1];
             POSEDB_ASSIGN_OR_RETURN(const auto model, ctx.store.GetModel(id));
             if (NotModified(req, res, model.sha256)) return core::OkStatus();
             POSEDB_ASSIGN_OR_RETURN(std::string bytes, ctx.store.GetOriginal(id));
             res.set_header("Content-Disposition",
                            "attachment; filename=\"" + id + "." + model.format + "\"");
             res.set_content(std::move(bytes), ContentTypeOf(model.format));
             return core::OkStatus();
           }));
}

}  // namespace posedb::api
