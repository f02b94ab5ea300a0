#include "api/camera_json.h"

#include <cmath>
#include <vector>

#include "api/resource_json.h"

namespace posedb::api {
namespace {

using Json = nlohmann::ordered_json;

core::Status Bad(const std::string& field, const std::string& what) {
  return core::InvalidArgumentError(field, "'" + field + "' " + what);
}

core::Result<double> Number(const Json& body, const std::string& field) {
  const Json& v = body.at(field);
  if (!v.is_number()) return Bad(field, "must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) return Bad(field, "must be finite");
  return x;
}

core::Result<std::vector<double>> Numbers(const Json& v, const std::string& field, size_t n) {
  if (!v.is_array() || (n != 0 && v.size() != n)) {
    return Bad(field, n ? "must be an array of " + std::to_string(n) + " numbers"
                        : "must be an array of numbers");
  }
  std::vector<double> out;
  for (const Json& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>()))
      return Bad(field, "must hold finite numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

template <int R, int C>
core::Result<Eigen::Matrix<double, R, C>> MatrixOf(const Json& v, const std::string& field) {
  if (!v.is_array() || v.size() != static_cast<size_t>(R)) {
    return Bad(field,
               "must be " + std::to_string(R) + " rows of " + std::to_string(C) + " numbers");
  }
  Eigen::Matrix<double, R, C> m;
  for (int r = 0; r < R; ++r) {
    POSEDB_ASSIGN_OR_RETURN(const std::vector<double> row,
                            Numbers(v[static_cast<size_t>(r)], field, C));
    for (int c = 0; c < C; ++c) m(r, c) = row[static_cast<size_t>(c)];
  }
  return m;
}

template <typename M>
Json MatrixJson(const M& m) {
  Json rows = Json::array();
  for (int r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

core::Result<ParsedCalibration> CalibrationFromJson(const Json& body) {
  if (!body.is_object())
    return core::InvalidArgumentError("body", "the body must be a JSON object");
  ParsedCalibration out;
  vision::CameraCalibration& c = out.calibration;
  const int kinds = static_cast<int>(body.contains("mm_per_px")) +
                    static_cast<int>(body.contains("homography")) +
                    static_cast<int>(body.contains("points"));
  if (kinds != 1) {
    return core::InvalidArgumentError(
        "calibration",
        "a camera needs exactly one of 'mm_per_px' (with 'origin_px'), "
        "'homography' or 'points'");
  }
  if (body.contains("mm_per_px")) {
    c.mapping = vision::TableMapping::kScale;
    POSEDB_ASSIGN_OR_RETURN(c.mm_per_px, Number(body, "mm_per_px"));
    if (!body.contains("origin_px")) return Bad("origin_px", "is needed with mm_per_px");
    POSEDB_ASSIGN_OR_RETURN(const std::vector<double> o,
                            Numbers(body["origin_px"], "origin_px", 2));
    c.origin_px = {o[0], o[1]};
  } else if (body.contains("homography")) {
    c.mapping = vision::TableMapping::kHomography;
    POSEDB_ASSIGN_OR_RETURN(c.H_TP, (MatrixOf<3, 3>(body["homography"], "homography")));
  } else {
    const Json& points = body["points"];
    if (!points.is_array()) return Bad("points", "must be an array of {\"px\", \"mm\"} pairs");
    std::vector<Eigen::Vector2d> px;
    std::vector<Eigen::Vector2d> mm;
    for (const Json& p : points) {
      if (!p.is_object() || !p.contains("px") || !p.contains("mm")) {
        return Bad("points", "must be an array of {\"px\": [u, v], \"mm\": [x, y]}");
      }
      POSEDB_ASSIGN_OR_RETURN(const std::vector<double> a, Numbers(p["px"], "points", 2));
      POSEDB_ASSIGN_OR_RETURN(const std::vector<double> b, Numbers(p["mm"], "points", 2));
      px.emplace_back(a[0], a[1]);
      mm.emplace_back(b[0], b[1]);
    }
    POSEDB_ASSIGN_OR_RETURN(const vision::HomographyFit fit, vision::HomographyFromPoints(px, mm));
    c.mapping = vision::TableMapping::kHomography;
    c.H_TP = fit.H_TP;
    out.fit = {{"points", px.size()}, {"rms_mm", fit.rms_mm}, {"max_mm", fit.max_mm}};
  }
  if (body.contains("intrinsics") && !body["intrinsics"].is_null()) {
    const Json& k = body["intrinsics"];
    if (!k.is_object()) return Bad("intrinsics", "must be {\"fx\", \"fy\", \"cx\", \"cy\"}");
    vision::Intrinsics in;
    for (const char* key : {"fx", "fy", "cx", "cy"}) {
      if (!k.contains(key)) return Bad("intrinsics", std::string("needs '") + key + "'");
    }
    POSEDB_ASSIGN_OR_RETURN(in.fx, Number(k, "fx"));
    POSEDB_ASSIGN_OR_RETURN(in.fy, Number(k, "fy"));
    POSEDB_ASSIGN_OR_RETURN(in.cx, Number(k, "cx"));
    POSEDB_ASSIGN_OR_RETURN(in.cy, Number(k, "cy"));
    c.intrinsics = in;
  }
  if (body.contains("distortion") && !body["distortion"].is_null()) {
    POSEDB_ASSIGN_OR_RETURN(c.distortion, Numbers(body["distortion"], "distortion", 0));
  }
  if (body.contains("height_mm") && !body["height_mm"].is_null()) {
    POSEDB_ASSIGN_OR_RETURN(c.height_mm, Number(body, "height_mm"));
  }
  if (body.contains("T_cam_table") && !body["T_cam_table"].is_null()) {
    POSEDB_ASSIGN_OR_RETURN(const Eigen::Matrix4d T,
                            (MatrixOf<4, 4>(body["T_cam_table"], "T_cam_table")));
    c.X_WT.matrix() = T;
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        T.row(3).head<3>().norm() > 1e-9 || std::abs(T(3, 3) - 1) > 1e-9) {
      return Bad("T_cam_table", "must be a rigid transform (rotation and translation)");
    }
  }
  if (body.contains("polarity") && !body["polarity"].is_null()) {
    const Json& p = body["polarity"];
    const auto polarity =
        p.is_string() ? vision::PolarityFromName(p.get<std::string>()) : std::nullopt;
    if (!polarity) return Bad("polarity", "must be auto, dark_on_light or light_on_dark");
    c.polarity = *polarity;
  }
  POSEDB_RETURN_IF_ERROR(vision::ValidateCalibration(c));
  return out;
}

Json CalibrationJson(const vision::CameraCalibration& c) {
  Json json = Json::object();
  if (c.mapping == vision::TableMapping::kScale) {
    json["mm_per_px"] = c.mm_per_px;
    json["origin_px"] = {c.origin_px.x(), c.origin_px.y()};
  } else {
    json["homography"] = MatrixJson(c.H_TP);
  }
  if (c.intrinsics) {
    json["intrinsics"] = {{"fx", c.intrinsics->fx},
                          {"fy", c.intrinsics->fy},
                          {"cx", c.intrinsics->cx},
                          {"cy", c.intrinsics->cy}};
  } else {
    json["intrinsics"] = nullptr;
  }
  json["distortion"] = c.distortion.empty() ? Json(nullptr) : Json(c.distortion);
  json["height_mm"] = c.height_mm > 0 ? Json(c.height_mm) : Json(nullptr);
  json["T_cam_table"] = MatrixJson(c.X_WT.matrix());
  json["polarity"] = std::string(vision::PolarityName(c.polarity));
  return json;
}

Json CameraJson(const storage::CameraRecord& camera, const Json& background) {
  Json json = {{"id", camera.id}, {"name", camera.name}};
  Json calibration;
  try {
    calibration = Json::parse(camera.calibration_json);
  } catch (const nlohmann::json::exception&) {
    calibration = Json::object();
  }
  for (const auto& [key, value] : calibration.items()) json[key] = value;
  json["background"] = background;
  json["created_at"] = TimeJson(camera.created_ms);
  json["updated_at"] = TimeJson(camera.updated_ms);
  const std::string self = "/v1/cameras/" + camera.id;
  json["links"] = {{"self", self},
                   {"calibrate", self + "/calibrate"},
                   {"background", self + "/background"},
                   {"match", "/v1/match?camera=" + camera.id}};
  return json;
}

core::Result<vision::CameraCalibration> CalibrationOf(const storage::CameraRecord& camera) {
  Json body;
  try {
    body = Json::parse(camera.calibration_json);
  } catch (const nlohmann::json::exception& e) {
    return core::DataLossError("bad_calibration",
                               "camera " + camera.id + " has an unreadable calibration");
  }
  auto parsed = CalibrationFromJson(body);
  if (!parsed.ok()) {
    return core::DataLossError("bad_calibration",
                               "camera " + camera.id + ": " + parsed.status().message());
  }
  return parsed->calibration;
}

}  // namespace posedb::api
