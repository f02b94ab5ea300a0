#include "matching/calibration_json.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace posedb::matching {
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
  const int kinds =
      static_cast<int>(body.contains("mm_per_px")) + static_cast<int>(body.contains("homography")) +
      static_cast<int>(body.contains("points")) + static_cast<int>(body.contains("X_CT"));
  if (kinds != 1) {
    return core::InvalidArgumentError(
        "calibration",
        "a camera needs exactly one of 'mm_per_px' (with 'origin_px'), "
        "'homography', 'points' or 'X_CT' (with 'intrinsics')");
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
  } else if (body.contains("X_CT")) {
    c.mapping = vision::TableMapping::kPerspective;
    POSEDB_ASSIGN_OR_RETURN(const Eigen::Matrix4d X, (MatrixOf<4, 4>(body["X_CT"], "X_CT")));
    c.X_CT.matrix() = X;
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
  if (body.contains("mapping") && !body["mapping"].is_null()) {
    const std::string kind(vision::TableMappingName(c.mapping));
    if (!body["mapping"].is_string() || body["mapping"].get<std::string>() != kind) {
      return Bad("mapping",
                 "is read-only and must be '" + kind + "' for these fields (or left out)");
    }
  }
  if (body.contains("calibration_report") && !body["calibration_report"].is_null()) {
    if (!body["calibration_report"].is_object()) {
      return Bad("calibration_report", "must be an object (it is read-only)");
    }
    out.report = body["calibration_report"];
  }
  POSEDB_RETURN_IF_ERROR(vision::ValidateCalibration(c));
  return out;
}

namespace {

bool SameLens(const vision::CameraCalibration& a, const vision::CameraCalibration& b) {
  if (a.intrinsics.has_value() != b.intrinsics.has_value()) return false;
  if (a.intrinsics) {
    const vision::Intrinsics& p = *a.intrinsics;
    const vision::Intrinsics& q = *b.intrinsics;
    if (p.fx != q.fx || p.fy != q.fy || p.cx != q.cx || p.cy != q.cy) return false;
  }
  return a.distortion == b.distortion;
}

bool SameMapping(const vision::CameraCalibration& a, const vision::CameraCalibration& b) {
  if (a.mapping != b.mapping) return false;
  switch (a.mapping) {
    case vision::TableMapping::kScale:
      return a.mm_per_px == b.mm_per_px && a.origin_px == b.origin_px;
    case vision::TableMapping::kHomography:
      return a.H_TP == b.H_TP;
    case vision::TableMapping::kPerspective:
      return a.X_CT.matrix() == b.X_CT.matrix();
  }
  return false;
}

// What a perspective camera's pose implies: its centre, tilt and resolution on the table.
Json CameraModelJson(const vision::CameraCalibration& c) {
  if (c.mapping != vision::TableMapping::kPerspective) return nullptr;
  const auto model = vision::CameraModel::Create(c);
  if (!model.ok()) return nullptr;
  const Eigen::Vector3d centre = *model->CameraCentre_T();
  const Eigen::Vector3d axis_T = c.X_CT.linear().transpose().col(2);
  const Eigen::Vector2d principal_px(c.intrinsics->cx + 0.5, c.intrinsics->cy + 0.5);
  const Eigen::Vector2d principal_T = model->TableOfPixel(principal_px);
  const double mm_per_px = std::sqrt(std::abs(model->Jacobian(principal_px).determinant()));
  return {{"centre_T", {centre.x(), centre.y(), centre.z()}},
          {"height_mm", centre.z()},
          {"tilt_deg", std::acos(std::clamp(-axis_T.z(), -1.0, 1.0)) * 180 / M_PI},
          {"principal_point_T", {principal_T.x(), principal_T.y()}},
          {"mm_per_px", mm_per_px}};
}

Json ReportPart(const Json& report, const char* key) {
  if (!report.is_object() || !report.contains(key) || !report[key].is_object()) return nullptr;
  return report[key];
}

}  // namespace

Json KeptReport(const vision::CameraCalibration& before, const Json& report,
                const vision::CameraCalibration& after) {
  const bool same_lens = SameLens(before, after);
  Json intrinsics = same_lens ? ReportPart(report, "intrinsics") : Json(nullptr);
  Json table = SameMapping(before, after) ? ReportPart(report, "table") : Json(nullptr);
  if (!table.is_null() && !same_lens) table["stale"] = true;
  return {{"intrinsics", intrinsics}, {"table", table}};
}

Json CalibrationJson(const vision::CameraCalibration& c, const Json& report) {
  Json json = Json::object();
  json["mapping"] = std::string(vision::TableMappingName(c.mapping));
  double height_mm = c.height_mm;
  switch (c.mapping) {
    case vision::TableMapping::kScale:
      json["mm_per_px"] = c.mm_per_px;
      json["origin_px"] = {c.origin_px.x(), c.origin_px.y()};
      break;
    case vision::TableMapping::kHomography:
      json["homography"] = MatrixJson(c.H_TP);
      break;
    case vision::TableMapping::kPerspective:
      json["X_CT"] = MatrixJson(c.X_CT.matrix());
      height_mm = -(c.X_CT.linear().transpose() * c.X_CT.translation()).z();
      break;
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
  json["height_mm"] = height_mm > 0 ? Json(height_mm) : Json(nullptr);
  json["T_cam_table"] = MatrixJson(c.X_WT.matrix());
  json["polarity"] = std::string(vision::PolarityName(c.polarity));
  json["camera_model"] = CameraModelJson(c);
  json["calibration_report"] = {{"intrinsics", ReportPart(report, "intrinsics")},
                                {"table", ReportPart(report, "table")}};
  return json;
}

core::Result<vision::CameraCalibration> CalibrationOf(const storage::CameraRecord& camera) {
  POSEDB_ASSIGN_OR_RETURN(ParsedCalibration parsed, ParsedCalibrationOf(camera));
  return std::move(parsed.calibration);
}

core::Result<ParsedCalibration> ParsedCalibrationOf(const storage::CameraRecord& camera) {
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
  return std::move(*parsed);
}

}  // namespace posedb::matching
