#include <cctype>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/httplib_include.h"

#include "api/camera_json.h"
#include "api/http_util.h"
#include "api/resource_json.h"
#include "api/routes.h"
#include "api/shed_queue.h"
#include "core/sha256.h"
#include "core/utf8.h"
#include "jobs/job_context.h"
#include "matching/calibration_json.h"
#include "vision/frame_io.h"

// Cell cameras: calibrations (scale, homography, points, a chessboard's homography or the
// camera's pose over it, the lens from several chessboard frames), height, the table-to-world
// transform, and an optional background frame.
namespace posedb::api {
namespace {

using matching::CalibrationFromJson;
using matching::CalibrationJson;
using matching::KeptReport;
using matching::ParsedCalibration;
using matching::ParsedCalibrationOf;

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
core::Status PutCamera(RouteContext& ctx, const Request& req, Response& res, std::string id,
                       bool replace) {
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
  // The measurements that still describe the new calibration are kept; a body's own report is
  // read-only and ignored.
  Json report = {{"intrinsics", nullptr}, {"table", nullptr}};
  if (existing.ok()) {
    if (auto before = ParsedCalibrationOf(*existing); before.ok()) {
      report = KeptReport(before->calibration, before->report, parsed.calibration);
    }
  }
  if (!parsed.fit.is_null()) {
    report["table"] = {{"method", "points"}, {"measured_at", TimeJson(now)}};
    for (const auto& [key, value] : parsed.fit.items()) report["table"][key] = value;
    report["table"]["stale"] = false;
  }
  storage::CameraRecord record;
  record.id = id;
  record.name = NameOf(body, existing.ok() ? existing->name : id);
  record.calibration_json = CalibrationJson(parsed.calibration, report).dump();
  record.created_ms = existing.ok() ? existing->created_ms : now;
  record.updated_ms = existing.ok() ? std::max(now, existing->updated_ms + 1) : now;
  storage::CameraRecord stored;
  if (existing.ok()) {
    POSEDB_ASSIGN_OR_RETURN(stored, ctx.store.UpdateCamera(record));
  } else {
    POSEDB_ASSIGN_OR_RETURN(stored, ctx.store.CreateCamera(record));
  }
  ctx.changes.CameraChanged(id);
  res.set_header("Location", "/v1/cameras/" + id);
  return ReplyCamera(ctx, res, existing.ok() ? 200 : 201, stored, parsed.fit);
}

// Stores a measured calibration of a camera with its report, and answers the camera with `fit`.
core::Status StoreCalibration(RouteContext& ctx, const storage::CameraRecord& camera,
                              const vision::CameraCalibration& calibration, const Json& report,
                              Response& res, const Json& fit) {
  POSEDB_RETURN_IF_ERROR(vision::ValidateCalibration(calibration));
  storage::CameraRecord record = camera;
  record.calibration_json = CalibrationJson(calibration, report).dump();
  record.updated_ms = std::max(jobs::WallClockMs(), camera.updated_ms + 1);
  POSEDB_ASSIGN_OR_RETURN(const storage::CameraRecord stored, ctx.store.UpdateCamera(record));
  ctx.changes.CameraChanged(camera.id);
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

core::Result<double> NonNegativeParam(const Request& req, const std::string& name) {
  const auto text = Param(req, name);
  char* end = nullptr;
  const double value = text ? std::strtod(text->c_str(), &end) : 0;
  if (!text || text->empty() || *end != '\0' || !std::isfinite(value) || value < 0) {
    return core::InvalidArgumentError(name, "query parameter '" + name + "' must be a number >= 0");
  }
  return value;
}

core::Result<bool> BoolParam(const Request& req, const std::string& name) {
  const auto text = Param(req, name);
  if (!text || *text == "false" || *text == "0") return false;
  if (*text == "true" || *text == "1" || text->empty()) return true;
  return core::InvalidArgumentError(name, "query parameter '" + name + "' must be true or false");
}

// Wrap without its load shedding.
httplib::Server::Handler WrapVision(std::string route_label, StatusHandler handler) {
  return [route_label = std::move(route_label), handler = std::move(handler)](const Request& req,
                                                                              Response& res) {
    CurrentRequest().route = route_label;
    const core::Status status = handler(req, res);
    if (!status.ok()) ReplyStatus(res, status);
  };
}

Json PatternJson(int cols, int rows, double square_mm) {
  return {{"cols", cols}, {"rows", rows}, {"square_mm", square_mm}};
}

Json SizeJson(int width, int height) { return {{"width", width}, {"height", height}}; }

// The frame size the stored lens was calibrated on, when it was.
std::optional<std::pair<int, int>> LensFrameSize(const Json& report) {
  if (!report.is_object() || !report.contains("intrinsics")) return std::nullopt;
  const Json& lens = report["intrinsics"];
  if (!lens.is_object() || !lens.contains("frame") || !lens["frame"].is_object()) {
    return std::nullopt;
  }
  const Json& frame = lens["frame"];
  if (!frame.contains("width") || !frame.contains("height") || !frame["width"].is_number() ||
      !frame["height"].is_number()) {
    return std::nullopt;
  }
  return std::make_pair(frame["width"].get<int>(), frame["height"].get<int>());
}

// The chessboard of a calibration request: inner corners (cols, rows) and the square's side.
struct ChessboardPattern {
  int cols = 0;
  int rows = 0;
  double square_mm = 0;
};
core::Result<ChessboardPattern> PatternOf(const Request& req) {
  ChessboardPattern board;
  POSEDB_ASSIGN_OR_RETURN(board.cols, IntParam(req, "cols", 0, 2, 100));
  POSEDB_ASSIGN_OR_RETURN(board.rows, IntParam(req, "rows", 0, 2, 100));
  if (board.cols == 0 || board.rows == 0) {
    return core::InvalidArgumentError(
        "pattern", "query parameters 'cols' and 'rows' (inner corners) are needed");
  }
  POSEDB_ASSIGN_OR_RETURN(board.square_mm, DoubleParam(req, "square_mm"));
  return board;
}

// The board's corners as `fitted` sees them, beside the corners as found: {"corners_px",
// "projected_px", "residuals_px"} (OpenCV's order from the origin corner, row by row), and
// their RMS and maximum. The board frame is the table's, as the fit chose it (origin at
// found[0], x along its row, y the way found[cols] lies), its face thickness_mm up.
struct CornerResiduals {
  Json corners_px = Json::array();
  Json projected_px = Json::array();
  Json residuals_px = Json::array();
  double rms_px = 0;
  double max_px = 0;
};
CornerResiduals ResidualsOf(const std::vector<Eigen::Vector2d>& found, int cols, int rows,
                            double square_mm, double thickness_mm,
                            const vision::CameraModel& fitted) {
  CornerResiduals out;
  const double y_sign =
      fitted.TableOfPixelAtHeight(found[static_cast<size_t>(cols)], thickness_mm).y() < 0 ? -1 : 1;
  double sum = 0;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      const Eigen::Vector2d& p = found[static_cast<size_t>(j * cols + i)];
      const Eigen::Vector2d q =
          fitted.PixelOfPoint({i * square_mm, y_sign * j * square_mm, thickness_mm});
      const double e = (q - p).norm();
      out.corners_px.push_back({p.x(), p.y()});
      out.projected_px.push_back({q.x(), q.y()});
      out.residuals_px.push_back(e);
      sum += e * e;
      out.max_px = std::max(out.max_px, e);
    }
  }
  out.rms_px = std::sqrt(sum / static_cast<double>(found.size()));
  return out;
}

void AddResiduals(const CornerResiduals& residuals, Json& fit) {
  fit["corners_px"] = residuals.corners_px;
  fit["projected_px"] = residuals.projected_px;
  fit["residuals_px"] = residuals.residuals_px;
}

// POST /calibrate: the table mapping from one chessboard frame. With intrinsics the camera's
// pose over the board (mapping=perspective, the default then), else a homography.
core::Status CalibrateTable(RouteContext& ctx, const Request& req, Response& res) {
  POSEDB_ASSIGN_OR_RETURN(const auto camera, ctx.store.GetCamera(req.matches[1]));
  POSEDB_ASSIGN_OR_RETURN(const ChessboardPattern board, PatternOf(req));
  const int cols = board.cols, rows = board.rows;
  const double square_mm = board.square_mm;
  double thickness_mm = 0;
  if (Param(req, "thickness_mm")) {
    POSEDB_ASSIGN_OR_RETURN(thickness_mm, NonNegativeParam(req, "thickness_mm"));
  }
  POSEDB_ASSIGN_OR_RETURN(const ParsedCalibration stored, ParsedCalibrationOf(camera));
  vision::CameraCalibration calibration = stored.calibration;
  std::string mapping = calibration.intrinsics ? "perspective" : "homography";
  if (const auto asked = Param(req, "mapping")) mapping = *asked;
  if (mapping != "perspective" && mapping != "homography") {
    return core::InvalidArgumentError(
        "mapping", "query parameter 'mapping' must be 'perspective' or 'homography'");
  }
  if (mapping == "perspective" && !calibration.intrinsics) {
    return core::InvalidArgumentError(
        "intrinsics",
        "a perspective calibration needs the camera's intrinsics: PUT them with the camera, or "
        "POST chessboard frames to /v1/cameras/" +
            camera.id + "/intrinsics/calibrate");
  }
  if (mapping == "homography" && thickness_mm > 0) {
    return core::InvalidArgumentError(
        "thickness_mm", "a board's thickness needs the perspective mapping (and intrinsics)");
  }
  POSEDB_ASSIGN_OR_RETURN(const vision::GrayImage image, vision::DecodeFrame(req.body));
  if (const auto size = LensFrameSize(stored.report);
      mapping == "perspective" && size &&
      (size->first != image.width || size->second != image.height)) {
    return core::InvalidContentError(
        "frame_size", "the lens was calibrated on " + std::to_string(size->first) + " x " +
                          std::to_string(size->second) + " frames, this one is " +
                          std::to_string(image.width) + " x " + std::to_string(image.height));
  }
  Json fit;
  if (mapping == "perspective") {
    POSEDB_ASSIGN_OR_RETURN(
        const vision::ChessboardPoseFit pose,
        vision::PoseFromChessboard(image, cols, rows, square_mm, thickness_mm, calibration));
    calibration.mapping = vision::TableMapping::kPerspective;
    calibration.X_CT = pose.X_CT;
    calibration.height_mm = 0;  // the pose's
    Json pattern = PatternJson(cols, rows, square_mm);
    pattern["thickness_mm"] = thickness_mm;
    fit = {{"method", "chessboard_pose"},
           {"measured_at", TimeJson(jobs::WallClockMs())},
           {"pattern", pattern},
           {"frame", SizeJson(image.width, image.height)},
           {"corners", pose.corners_px.size()},
           {"square_px", pose.square_px},
           {"rms_px", pose.rms_px},
           {"max_px", pose.max_px},
           {"rms_mm", pose.rms_mm},
           {"max_mm", pose.max_mm},
           {"origin_px", {pose.corners_px[0].x(), pose.corners_px[0].y()}},
           {"stale", false}};
    POSEDB_ASSIGN_OR_RETURN(const vision::CameraModel fitted,
                            vision::CameraModel::Create(calibration));
    AddResiduals(ResidualsOf(pose.corners_px, cols, rows, square_mm, thickness_mm, fitted), fit);
  } else {
    POSEDB_ASSIGN_OR_RETURN(
        const vision::ChessboardFit board,
        vision::CalibrateChessboard(image, cols, rows, square_mm, &calibration));
    calibration.mapping = vision::TableMapping::kHomography;
    calibration.H_TP = board.homography.H_TP;
    if (stored.calibration.mapping == vision::TableMapping::kPerspective) {
      calibration.height_mm = 0;  // was the pose's; a homography has no height of its own
    }
    fit = {{"method", "chessboard"},
           {"measured_at", TimeJson(jobs::WallClockMs())},
           {"pattern", PatternJson(cols, rows, square_mm)},
           {"frame", SizeJson(image.width, image.height)},
           {"corners", board.corners_px.size()},
           {"square_px", board.square_px},
           {"rms_mm", board.homography.rms_mm},
           {"max_mm", board.homography.max_mm},
           {"origin_px", {board.corners_px[0].x(), board.corners_px[0].y()}},
           {"stale", false}};
    // The corners as found: the fit's are undistorted by the lens, so distorted back.
    POSEDB_ASSIGN_OR_RETURN(const vision::CameraModel fitted,
                            vision::CameraModel::Create(calibration));
    std::vector<Eigen::Vector2d> found = board.corners_px;
    if (calibration.intrinsics) {
      vision::CameraCalibration only_lens = calibration;
      only_lens.H_TP = Eigen::Matrix3d::Identity();
      only_lens.height_mm = 0;
      POSEDB_ASSIGN_OR_RETURN(const vision::CameraModel lens,
                              vision::CameraModel::Create(only_lens));
      for (Eigen::Vector2d& p : found) p = lens.PixelOfTable(p);
    }
    const CornerResiduals residuals = ResidualsOf(found, cols, rows, square_mm, 0, fitted);
    fit["rms_px"] = residuals.rms_px;
    fit["max_px"] = residuals.max_px;
    AddResiduals(residuals, fit);
  }
  Json report = KeptReport(stored.calibration, stored.report, calibration);
  report["table"] = fit;
  return StoreCalibration(ctx, camera, calibration, report, res, fit);
}

// The frames of a multipart body, in the order sent, each with a name for errors: the part's
// file name, else its field name and position.
struct FramePart {
  std::string name;
  std::string bytes;
};

constexpr size_t kMaxIntrinsicsFrames = 64;

// Answers a problem about one frame of several: the frame's index and name in "frame" and
// "frame_name", the frame's reasons (unreadable, no chessboard, another size) 422. Returns OK:
// the answer is made.
core::Status ReplyFrameProblem(Response& res, const core::Status& status, size_t index,
                               const std::string& name) {
  Problem problem =
      MakeProblem(HttpStatusFor(status), status.reason(),
                  "frame " + std::to_string(index) + " (" + name + "): " + status.message());
  problem.extra["frame"] = index;
  problem.extra["frame_name"] = name;
  ReplyProblem(res, problem);
  return core::OkStatus();
}

// POST /intrinsics/calibrate: the lens (intrinsics and distortion) from several frames of a
// chessboard, as multipart/form-data with one frame per part (PNG, JPEG, PGM; raw 8-bit gray
// with ?width=&height=).
core::Status CalibrateIntrinsics(RouteContext& ctx, const Request& req, Response& res,
                                 const httplib::ContentReader& reader) {
  // The body is read before anything is judged, so an answer never leaves bytes unread.
  std::vector<FramePart> parts;
  size_t fields = 0;
  if (req.is_multipart_form_data()) {
    reader(
        [&](const httplib::MultipartFormData& header) {
          ++fields;
          const std::string field = header.name.empty() ? "frame" : header.name;
          parts.push_back({header.filename.empty() ? field + " #" + std::to_string(parts.size())
                                                   : header.filename,
                           {}});
          return parts.size() <= kMaxIntrinsicsFrames;
        },
        [&](const char* data, size_t size) {
          if (!parts.empty()) parts.back().bytes.append(data, size);
          return true;
        });
  } else {
    DrainBody(reader);
    ReplyProblem(res, MakeProblem(415, "multipart_required",
                                  "send the chessboard frames as multipart/form-data, one frame "
                                  "per part (curl -F frame=@view1.png -F frame=@view2.png ...)"));
    return core::OkStatus();
  }
  if (parts.size() > kMaxIntrinsicsFrames) {
    res.set_header("Connection", "close");
    return core::ResourceExhaustedError(
        "too_many_frames",
        "a lens calibration takes at most " + std::to_string(kMaxIntrinsicsFrames) + " frames");
  }
  POSEDB_ASSIGN_OR_RETURN(const auto camera, ctx.store.GetCamera(req.matches[1]));
  POSEDB_ASSIGN_OR_RETURN(const ChessboardPattern board, PatternOf(req));
  const int cols = board.cols, rows = board.rows;
  const double square_mm = board.square_mm;
  vision::IntrinsicsOptions options;
  POSEDB_ASSIGN_OR_RETURN(options.coefficients, IntParam(req, "coefficients", 5, 4, 8));
  if (options.coefficients != 4 && options.coefficients != 5 && options.coefficients != 8) {
    return core::InvalidArgumentError("coefficients",
                                      "query parameter 'coefficients' must be 4, 5 or 8");
  }
  POSEDB_ASSIGN_OR_RETURN(const bool fix_aspect, BoolParam(req, "fix_aspect_ratio"));
  POSEDB_ASSIGN_OR_RETURN(const bool zero_tangential, BoolParam(req, "zero_tangential"));
  options.fix_aspect_ratio = fix_aspect;
  options.zero_tangential = zero_tangential;
  POSEDB_ASSIGN_OR_RETURN(const int width, IntParam(req, "width", 0, 1, vision::kMaxFrameSide));
  POSEDB_ASSIGN_OR_RETURN(const int height, IntParam(req, "height", 0, 1, vision::kMaxFrameSide));
  if ((width == 0) != (height == 0)) {
    return core::InvalidArgumentError("width", "raw frames need both 'width' and 'height'");
  }
  if (parts.size() < static_cast<size_t>(vision::kMinIntrinsicsViews)) {
    return core::InvalidArgumentError(
        "views", "a lens calibration needs at least " +
                     std::to_string(vision::kMinIntrinsicsViews) +
                     " chessboard frames (8 or more, tilted differently, are better), got " +
                     std::to_string(parts.size()));
  }
  // Each frame decoded and its corners found; the first failure is named.
  std::vector<std::vector<Eigen::Vector2d>> views;
  int frame_width = 0;
  int frame_height = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    vision::GrayImage decoded;
    vision::GrayView frame;
    if (width > 0) {
      auto raw = vision::RawFrame(parts[i].bytes, width, height);
      if (!raw.ok()) return ReplyFrameProblem(res, raw.status(), i, parts[i].name);
      frame = *raw;
    } else {
      auto image = vision::DecodeFrame(parts[i].bytes);
      if (!image.ok()) return ReplyFrameProblem(res, image.status(), i, parts[i].name);
      decoded = std::move(*image);
      frame = vision::GrayView(decoded);
    }
    if (i == 0) {
      frame_width = frame.width;
      frame_height = frame.height;
    } else if (frame.width != frame_width || frame.height != frame_height) {
      return ReplyFrameProblem(
          res,
          core::InvalidContentError(
              "frame_size", "it is " + std::to_string(frame.width) + " x " +
                                std::to_string(frame.height) + ", frame 0 is " +
                                std::to_string(frame_width) + " x " + std::to_string(frame_height)),
          i, parts[i].name);
    }
    auto corners = vision::ChessboardCorners(frame, cols, rows);
    if (!corners.ok()) return ReplyFrameProblem(res, corners.status(), i, parts[i].name);
    views.push_back(std::move(*corners));
  }
  POSEDB_ASSIGN_OR_RETURN(const vision::IntrinsicsFit lens,
                          vision::IntrinsicsFromChessboards(views, cols, rows, square_mm,
                                                            frame_width, frame_height, options));
  POSEDB_ASSIGN_OR_RETURN(const ParsedCalibration stored, ParsedCalibrationOf(camera));
  vision::CameraCalibration calibration = stored.calibration;
  calibration.intrinsics = lens.intrinsics;
  calibration.distortion = lens.distortion;
  Json frames = Json::array();
  double worst = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    frames.push_back({{"frame", i},
                      {"name", parts[i].name},
                      {"rms_px", lens.view_rms_px[i]},
                      {"tilt_deg", lens.view_tilt_deg[i]}});
    worst = std::max(worst, lens.view_rms_px[i]);
    // Each view's corners through the new lens at its board's pose: the board frame B (z
    // away from the camera) turned over, so that the camera looks down at it.
    vision::CameraCalibration view = calibration;
    view.mapping = vision::TableMapping::kPerspective;
    view.height_mm = 0;
    view.X_CT = lens.X_CB[i];
    if ((lens.X_CB[i].inverse().translation()).z() < 0) {
      view.X_CT = lens.X_CB[i] * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX());
    }
    if (auto model = vision::CameraModel::Create(view); model.ok()) {
      AddResiduals(ResidualsOf(views[i], cols, rows, square_mm, 0, *model), frames.back());
    }
  }
  const Json fit = {{"method", "chessboards"},
                    {"measured_at", TimeJson(jobs::WallClockMs())},
                    {"pattern", PatternJson(cols, rows, square_mm)},
                    {"frame", SizeJson(frame_width, frame_height)},
                    {"coefficients", options.coefficients},
                    {"rms_px", lens.rms_px},
                    {"max_frame_rms_px", worst},
                    {"coverage", lens.coverage},
                    {"std_dev",
                     {{"fx", lens.intrinsics_std_dev.fx},
                      {"fy", lens.intrinsics_std_dev.fy},
                      {"cx", lens.intrinsics_std_dev.cx},
                      {"cy", lens.intrinsics_std_dev.cy},
                      {"distortion", lens.distortion_std_dev}}},
                    {"frames", frames}};
  Json report = KeptReport(stored.calibration, stored.report, calibration);
  report["intrinsics"] = fit;
  return StoreCalibration(ctx, camera, calibration, report, res, fit);
}

}  // namespace

void InstallCameraRoutes(httplib::Server& http, RouteContext& ctx) {
  http.Post("/v1/cameras", Wrap("/v1/cameras", [&ctx](const Request& req, Response& res) {
              return PutCamera(ctx, req, res, "", false);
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
  http.Put(kCameraPath, Wrap("/v1/cameras/{id}", [&ctx](const Request& req, Response& res) {
             return PutCamera(ctx, req, res, req.matches[1], true);
           }));
  http.Delete(kCameraPath, Wrap("/v1/cameras/{id}", [&ctx](const Request& req, Response& res) {
                const std::string id = req.matches[1];
                POSEDB_RETURN_IF_ERROR(ctx.store.DeleteCamera(id));
                ctx.changes.CameraChanged(id);
                res.status = 204;
                return core::OkStatus();
              }));
  http.Post(std::string(kCameraPath) + "/calibrate",
            WrapVision("/v1/cameras/{id}/calibrate", [&ctx](const Request& req, Response& res) {
              return CalibrateTable(ctx, req, res);
            }));
  http.Post(std::string(kCameraPath) + "/intrinsics/calibrate",
            [&ctx](const Request& req, Response& res, const httplib::ContentReader& reader) {
              if (ShedThisConnection()) {
                DrainBody(reader);
                return ReplyOverloaded(res);
              }
              CurrentRequest().route = "/v1/cameras/{id}/intrinsics/calibrate";
              const core::Status status = CalibrateIntrinsics(ctx, req, res, reader);
              if (!status.ok()) ReplyStatus(res, status);
            });
  http.Put(std::string(kCameraPath) + "/background",
           WrapVision("/v1/cameras/{id}/background", [&ctx](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(storage::CameraRecord camera,
                                     ctx.store.GetCamera(req.matches[1]));
             POSEDB_ASSIGN_OR_RETURN(const core::GrayImage image, vision::DecodeFrame(req.body));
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
             ctx.changes.CameraChanged(camera.id);
             return ReplyCamera(ctx, res, 200, camera);
           }));
  http.Delete(std::string(kCameraPath) + "/background",
              Wrap("/v1/cameras/{id}/background", [&ctx](const Request& req, Response& res) {
                POSEDB_ASSIGN_OR_RETURN(storage::CameraRecord camera,
                                        ctx.store.GetCamera(req.matches[1]));
                POSEDB_RETURN_IF_ERROR(ctx.store.DeleteCameraBackground(camera.id));
                camera.updated_ms = std::max(jobs::WallClockMs(), camera.updated_ms + 1);
                POSEDB_RETURN_IF_ERROR(ctx.store.UpdateCamera(camera).status());
                ctx.changes.CameraChanged(camera.id);
                res.status = 204;
                return core::OkStatus();
              }));
}

}  // namespace posedb::api
