// Camera calibrations as JSON (matching/calibration_json.h): the perspective mapping's X_CT, the
// read-only mapping, camera model and calibration report, and which measurements a new calibration
// keeps.
#include "matching/calibration_json.h"

#include <cmath>

#include <gtest/gtest.h>

namespace posedb::matching {
namespace {

using Json = nlohmann::ordered_json;

// A camera 800 mm above the table origin looking straight down: image right is table +x, image
// down table -y (X_CT = diag(1, -1, -1) and 800 mm along the optical axis).
Json PerspectiveBody() {
  return Json::parse(R"({
    "X_CT": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 800], [0, 0, 0, 1]],
    "intrinsics": {"fx": 1000, "fy": 1000, "cx": 639.5, "cy": 479.5},
    "distortion": [-0.2, 0.03, 0, 0, 0],
    "T_cam_table": [[1, 0, 0, 100], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
}

TEST(CalibrationJsonTest, PerspectiveCamerasRoundTripWithTheirModel) {
  const auto parsed = CalibrationFromJson(PerspectiveBody());
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->calibration.mapping, vision::TableMapping::kPerspective);
  const Json json = CalibrationJson(parsed->calibration);
  EXPECT_EQ(json["mapping"], "perspective");
  EXPECT_EQ(json["X_CT"], PerspectiveBody()["X_CT"]);
  EXPECT_FALSE(json.contains("homography"));
  EXPECT_DOUBLE_EQ(json["height_mm"].get<double>(), 800);  // the pose's
  EXPECT_EQ(json["T_cam_table"][0][3], 100.0);             // kept with its meaning
  const Json& model = json["camera_model"];
  EXPECT_EQ(model["centre_T"], Json({0.0, 0.0, 800.0}));
  EXPECT_NEAR(model["tilt_deg"].get<double>(), 0, 1e-9);
  EXPECT_NEAR(model["mm_per_px"].get<double>(), 0.8, 1e-6);
  EXPECT_NEAR(model["principal_point_T"][0].get<double>(), 0, 1e-9);
  EXPECT_TRUE(json["calibration_report"]["intrinsics"].is_null());
  EXPECT_TRUE(json["calibration_report"]["table"].is_null());
  // What a camera shows parses back to the same calibration (GET, edit, PUT).
  const auto again = CalibrationFromJson(json);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(CalibrationJson(again->calibration), json);
}

TEST(CalibrationJsonTest, BadPerspectiveBodiesNameTheirField) {
  Json body = PerspectiveBody();
  body.erase("intrinsics");
  body.erase("distortion");
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "intrinsics");
  body = PerspectiveBody();
  body["X_CT"][2][3] = -800;  // the camera under the table
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "X_CT");
  body = PerspectiveBody();
  body["X_CT"][0][0] = 2;
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "X_CT");
  body = PerspectiveBody();
  body["X_CT"] = {1, 2, 3};
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "X_CT");
  body = PerspectiveBody();
  body["homography"] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "calibration");
  body = PerspectiveBody();
  body["height_mm"] = 500;
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "height_mm");
  body = PerspectiveBody();
  body["mapping"] = "homography";
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "mapping");
  body["mapping"] = "perspective";
  EXPECT_TRUE(CalibrationFromJson(body).ok());
  body["calibration_report"] = "measured";
  EXPECT_EQ(CalibrationFromJson(body).status().reason(), "calibration_report");
}

TEST(CalibrationJsonTest, ScaleCamerasShowTheirMappingAndNoModel) {
  const auto parsed =
      CalibrationFromJson(Json::parse(R"({"mm_per_px": 0.25, "origin_px": [320, 240]})"));
  ASSERT_TRUE(parsed.ok());
  const Json json = CalibrationJson(parsed->calibration);
  EXPECT_EQ(json["mapping"], "scale");
  EXPECT_EQ(json["mm_per_px"], 0.25);
  EXPECT_TRUE(json["camera_model"].is_null());
  EXPECT_TRUE(json["height_mm"].is_null());
}

TEST(CalibrationJsonTest, ReportsLastWhileWhatTheyMeasuredStays) {
  const vision::CameraCalibration before = CalibrationFromJson(PerspectiveBody())->calibration;
  const Json report = {{"intrinsics", {{"method", "chessboards"}, {"rms_px", 0.1}}},
                       {"table", {{"method", "chessboard_pose"}, {"stale", false}}}};
  // The same camera (a new polarity): both kept.
  vision::CameraCalibration same = before;
  same.polarity = vision::Polarity::kDarkOnLight;
  Json kept = KeptReport(before, report, same);
  EXPECT_EQ(kept["intrinsics"]["method"], "chessboards");
  EXPECT_EQ(kept["table"]["stale"], false);
  // A new lens: the lens report goes, the pose's is kept but stale.
  vision::CameraCalibration lens = before;
  lens.distortion[0] = -0.21;
  kept = KeptReport(before, report, lens);
  EXPECT_TRUE(kept["intrinsics"].is_null());
  EXPECT_EQ(kept["table"]["stale"], true);
  // A new pose: the pose's report goes, the lens's stays.
  vision::CameraCalibration moved = before;
  moved.X_CT.translation().z() = 900;
  kept = KeptReport(before, report, moved);
  EXPECT_EQ(kept["intrinsics"]["method"], "chessboards");
  EXPECT_TRUE(kept["table"].is_null());
  // Stored with the calibration and shown back.
  const Json stored = CalibrationJson(before, report);
  EXPECT_EQ(stored["calibration_report"]["table"]["method"], "chessboard_pose");
  EXPECT_EQ(CalibrationFromJson(stored)->report, stored["calibration_report"]);
}

}  // namespace
}  // namespace posedb::matching
