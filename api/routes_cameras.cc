#include <cctype>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "api/httplib_include.h"

#include "api/camera_json.h"
#include "api/http_util.h"
#include "api/match_service.h"
#include "api/routes.h"
#include "core/sha256.h"
#include "core/utf8.h"
#include "jobs/job_context.h"
#include "vision/frame_io.h"

// Cell cameras: calibrations (scale, homography, points, chessboard), lens and height, the
// table-to-world transform, and an optional background frame.
namespace posedb::api {
namespace {

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

constexpr char kCameraPath[] = R"(/v1/cameras/([A-Za-z0-9_\-]{1,64}))";

core::Result<Json> JsonBody(const Request& req) {
  try {
    return Json::parse(req.body);
  } catch (const nlohmann::json::exception& e) {
    return core::InvalidArgumentError("body", std::string("the body is not JSON: ") + e.what());
  }
}

Json BackgroundJson(storage::Store& store, const std::string& camera_id) {
  auto background = store.GetCameraBackground(camera_id);
  if (!background.ok()) return nullptr;
  return {
      {"width", background->width}, {"height", background->height}, {"sha256", background->sha256}};
}

core::Status ReplyCamera(RouteContext& ctx, Response& res, int status,
                         const storage::CameraRecord& camera, const Json& fit = nullptr) {
  Json body = CameraJson(camera, BackgroundJson(ctx.store, camera.id));
  if (!fit.is_null()) body["fit"] = fit;
  ReplyJson(res, status, body);
  return core::OkStatus();
}

bool ValidId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  }
  return true;
}

std::string NameOf(const Json& body, const std::string& fallback) {
  if (body.contains("name") && body["name"].is_string()) {
    std::string name = body["name"].get<std::string>();
    name.resize(core::Utf8Prefix(name, 200).size());  // whole characters only
    if (!name.empty()) return name;
  }
  return fallback;
}

// Creates (POST, or PUT of an unknown id) or replaces (PUT) a camera from a JSON body.
core::Status PutCamera(RouteContext& ctx, MatchService& match, const Request& req, Response& res,
                       std::string id, bool replace) {
  POSEDB_ASSIGN_OR_RETURN(const Json body, JsonBody(req));
  POSEDB_ASSIGN_OR_RETURN(const ParsedCalibration parsed, CalibrationFromJson(body));
  if (id.empty()) {
    id = body.contains("id") && body["id"].is_string() ? body["id"].get<std::string>()
                                                       : storage::NewId("c");
  }
  if (!ValidId(id)) {
    return core::InvalidArgumentError("id", "a camera id is 1 to 64 letters, digits, _ or -");
  }
  const storage::TimestampMs now = jobs::WallClockMs();
  auto existing = ctx.store.GetCamera(id);
  if (existing.ok() && !replace) {
    return core::AlreadyExistsError("camera_exists", "camera " + id +
                                                         " exists already (PUT "
                                                         "/v1/cameras/" +
                                                         id + " replaces it)");
  }
  if (!existing.ok() && existing.status().code() != core::StatusCode::kNotFound) {
    return existing.status();
  }
  storage::CameraRecord record;
  record.id = id;
  record.name = NameOf(body, existing.ok() ? existing->name : id);
  record.calibration_json = CalibrationJson(parsed.calibration).dump();
  record.created_ms = existing.ok() ? existing->created_ms : now;
  record.updated_ms = existing.ok() ? std::max(now, existing->updated_ms + 1) : now;
  storage::CameraRecord stored;
  if (existing.ok()) {
    POSEDB_ASSIGN_OR_RETURN(stored, ctx.store.UpdateCamera(record));
  } else {
    POSEDB_ASSIGN_OR_RETURN(stored, ctx.store.CreateCamera(record));
  }
  POSEDB_RETURN_IF_ERROR(match.RefreshCamera(id));
  res.set_header("Location", "/v1/cameras/" + id);
  return ReplyCamera(ctx, res, existing.ok() ? 200 : 201, stored, parsed.fit);
}

// Replaces only the table mapping of a stored camera, keeping lens, height, T and polarity.
core::Status StoreHomography(RouteContext& ctx, MatchService& match,
                             const storage::CameraRecord& camera, const Eigen::Matrix3d& H_TP,
                             Response& res, const Json& fit) {
  POSEDB_ASSIGN_OR_RETURN(vision::CameraCalibration calibration, CalibrationOf(camera));
  calibration.mapping = vision::TableMapping::kHomography;
  calibration.H_TP = H_TP;
  POSEDB_RETURN_IF_ERROR(vision::ValidateCalibration(calibration));
  storage::CameraRecord record = camera;
  record.calibration_json = CalibrationJson(calibration).dump();
  record.updated_ms = std::max(jobs::WallClockMs(), camera.updated_ms + 1);
  POSEDB_ASSIGN_OR_RETURN(const storage::CameraRecord stored, ctx.store.UpdateCamera(record));
  POSEDB_RETURN_IF_ERROR(match.RefreshCamera(camera.id));
  return ReplyCamera(ctx, res, 200, stored, fit);
}

core::Result<double> DoubleParam(const Request& req, const std::string& name) {
  const auto text = Param(req, name);
  if (!text) return core::InvalidArgumentError(name, "query parameter '" + name + "' is needed");
  char* end = nullptr;
  const double value = std::strtod(text->c_str(), &end);
  if (text->empty() || *end != '\0' || !std::isfinite(value) || value <= 0) {
    return core::InvalidArgumentError(name,
                                      "query parameter '" + name + "' must be a positive number");
  }
  return value;
}

// Wrap, with frames that cannot be read answered 422 (ReplyVisionStatus).
httplib::Server::Handler WrapVision(std::string route_label, StatusHandler handler) {
  return [route_label = std::move(route_label), handler = std::move(handler)](const Request& req,
                                                                              Response& res) {
    CurrentRequest().route = route_label;
    const core::Status status = handler(req, res);
    if (!status.ok()) ReplyVisionStatus(res, status);
  };
}

}  // namespace

void InstallCameraRoutes(httplib::Server& http, RouteContext& ctx,
                         std::shared_ptr<MatchService> match) {
  http.Post("/v1/cameras", Wrap("/v1/cameras", [&ctx, match](const Request& req, Response& res) {
              return PutCamera(ctx, *match, req, res, "", false);
            }));
  http.Get("/v1/cameras", Wrap("/v1/cameras", [&ctx](const Request&, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto cameras, ctx.store.ListCameras());
             Json list = Json::array();
             for (const auto& c : cameras)
               list.push_back(CameraJson(c, BackgroundJson(ctx.store, c.id)));
             ReplyJson(res, 200, {{"cameras", list}});
             return core::OkStatus();
           }));
  http.Get(kCameraPath, Wrap("/v1/cameras/{id}", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto camera, ctx.store.GetCamera(req.matches[1]));
             return ReplyCamera(ctx, res, 200, camera);
           }));
  http.Put(kCameraPath, Wrap("/v1/cameras/{id}", [&ctx, match](const Request& req, Response& res) {
             return PutCamera(ctx, *match, req, res, req.matches[1], true);
           }));
  http.Delete(kCameraPath,
              Wrap("/v1/cameras/{id}", [&ctx, match](const Request& req, Response& res) {
                const std::string id = req.matches[1];
                POSEDB_RETURN_IF_ERROR(ctx.store.DeleteCamera(id));
                POSEDB_RETURN_IF_ERROR(match->RefreshCamera(id));
                res.status = 204;
                return core::OkStatus();
              }));
  http.Post(
      std::string(kCameraPath) + "/calibrate",
      WrapVision("/v1/cameras/{id}/calibrate", [&ctx, match](const Request& req, Response& res) {
        POSEDB_ASSIGN_OR_RETURN(const auto camera, ctx.store.GetCamera(req.matches[1]));
        POSEDB_ASSIGN_OR_RETURN(const int cols, IntParam(req, "cols", 0, 2, 100));
        POSEDB_ASSIGN_OR_RETURN(const int rows, IntParam(req, "rows", 0, 2, 100));
        if (cols == 0 || rows == 0) {
          return core::InvalidArgumentError(
              "pattern", "query parameters 'cols' and 'rows' (inner corners) are needed");
        }
        POSEDB_ASSIGN_OR_RETURN(const double square_mm, DoubleParam(req, "square_mm"));
        POSEDB_ASSIGN_OR_RETURN(const vision::GrayImage image, vision::DecodeFrame(req.body));
        POSEDB_ASSIGN_OR_RETURN(const vision::CameraCalibration lens, CalibrationOf(camera));
        POSEDB_ASSIGN_OR_RETURN(const vision::ChessboardFit fit,
                                vision::CalibrateChessboard(image, cols, rows, square_mm, &lens));
        const Json fit_json = {{"method", "chessboard"},
                               {"corners", fit.corners_px.size()},
                               {"square_px", fit.square_px},
                               {"rms_mm", fit.homography.rms_mm},
                               {"max_mm", fit.homography.max_mm},
                               {"origin_px", {fit.corners_px[0].x(), fit.corners_px[0].y()}}};
        return StoreHomography(ctx, *match, camera, fit.homography.H_TP, res, fit_json);
      }));
  http.Put(
      std::string(kCameraPath) + "/background",
      WrapVision("/v1/cameras/{id}/background", [&ctx, match](const Request& req, Response& res) {
        POSEDB_ASSIGN_OR_RETURN(storage::CameraRecord camera, ctx.store.GetCamera(req.matches[1]));
        POSEDB_ASSIGN_OR_RETURN(const vision::GrayImage image, vision::DecodeFrame(req.body));
        storage::CameraBackgroundRecord record;
        record.camera_id = camera.id;
        record.image = req.body;
        record.width = image.width;
        record.height = image.height;
        record.sha256 = core::Sha256Hex(req.body);
        record.updated_ms = jobs::WallClockMs();
        POSEDB_RETURN_IF_ERROR(ctx.store.PutCameraBackground(record));
        // Touch the camera so that other servers' caches reload it.
        camera.updated_ms = std::max(record.updated_ms, camera.updated_ms + 1);
        POSEDB_ASSIGN_OR_RETURN(camera, ctx.store.UpdateCamera(camera));
        POSEDB_RETURN_IF_ERROR(match->RefreshCamera(camera.id));
        return ReplyCamera(ctx, res, 200, camera);
      }));
  http.Delete(std::string(kCameraPath) + "/background",
              Wrap("/v1/cameras/{id}/background", [&ctx, match](const Request& req, Response& res) {
                POSEDB_ASSIGN_OR_RETURN(storage::CameraRecord camera,
                                        ctx.store.GetCamera(req.matches[1]));
                POSEDB_RETURN_IF_ERROR(ctx.store.DeleteCameraBackground(camera.id));
                camera.updated_ms = std::max(jobs::WallClockMs(), camera.updated_ms + 1);
                POSEDB_RETURN_IF_ERROR(ctx.store.UpdateCamera(camera).status());
                POSEDB_RETURN_IF_ERROR(match->RefreshCamera(camera.id));
                res.status = 204;
                return core::OkStatus();
              }));
}

}  // namespace posedb::api
