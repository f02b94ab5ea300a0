// Camera calibrations through the real `posedb serve`: a camera with a lens, its pose over a
// synthesised chessboard frame (POST /calibrate), its lens from several frames (POST
// /intrinsics/calibrate), and the problems bad frames get.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

// Eigen (through the synthesiser) before httplib.
#include "core/png.h"
#include "tests/support/cell_frames.h"
#include "tests/support/server_process.h"
#include "tests/support/test_paths.h"
#include "vision/camera.h"
#include "vision/frame_io.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

namespace posedb {
namespace {

using nlohmann::json;
using testing::CameraOverTable;
using testing::CellCamera;
using testing::CellChessboard;
using testing::CellScene;
using testing::ServerProcess;

json Problem(const httplib::Result& res, int status, const std::string& reason) {
  EXPECT_TRUE(res);
  if (!res) return nullptr;
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json") << res->body;
  const json problem = json::parse(res->body);
  EXPECT_EQ(problem["status"], status);
  EXPECT_EQ(problem["type"], "urn:posedb:problem:" + reason) << res->body;
  return problem;
}

std::string Png(const vision::GrayImage& image) { return *core::EncodePng(image); }

Eigen::Isometry3d IsometryOf(const json& rows) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) X.matrix()(r, c) = rows[r][c].get<double>();
  }
  return X;
}

json LensJson(const CellCamera& camera) {
  return {{"intrinsics",
           {{"fx", camera.intrinsics.fx},
            {"fy", camera.intrinsics.fy},
            {"cx", camera.intrinsics.cx},
            {"cy", camera.intrinsics.cy}}},
          {"distortion", camera.distortion}};
}

// A calibration's per-corner report: `count` corners as found and as the fitted model projects
// them, each residual their distance, and their RMS and maximum the report's rms_px and max_px.
void ExpectCornerResiduals(const json& fit, size_t count) {
  ASSERT_EQ(fit["corners_px"].size(), count) << fit.dump();
  ASSERT_EQ(fit["projected_px"].size(), count);
  ASSERT_EQ(fit["residuals_px"].size(), count);
  double sum = 0;
  double max = 0;
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector2d found(fit["corners_px"][i][0].get<double>(),
                                fit["corners_px"][i][1].get<double>());
    const Eigen::Vector2d projected(fit["projected_px"][i][0].get<double>(),
                                    fit["projected_px"][i][1].get<double>());
    const double e = fit["residuals_px"][i].get<double>();
    EXPECT_NEAR(e, (projected - found).norm(), 1e-9) << i;
    sum += e * e;
    max = std::max(max, e);
  }
  EXPECT_NEAR(std::sqrt(sum / static_cast<double>(count)), fit["rms_px"].get<double>(), 1e-6);
  EXPECT_NEAR(max, fit["max_px"].get<double>(), 1e-9);
}

class CameraServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.File("posedb.sqlite"));
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(120, 0);
  }

  testing::TempDir dir_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(CameraServerTest, ChessboardFrameGivesThePerspectiveCameraAndItsReport) {
  // The cell: 1280 x 960, 900 mm up, tilted 12 degrees, barrel distortion.
  CellCamera camera;
  camera.intrinsics = {1195, 1192, 644.1, 477.6};
  camera.distortion = {-0.22, 0.04, 2e-4, -1e-4, 0};
  camera.X_CT = CameraOverTable(900, 12, 70, {0, 0}, 0);
  json body = LensJson(camera);
  body["name"] = "cell 7";
  body["mm_per_px"] = 0.75;
  body["origin_px"] = {640, 480};
  body["T_cam_table"] = {{1, 0, 0, 250}, {0, 1, 0, -80}, {0, 0, 1, 12}, {0, 0, 0, 1}};
  auto put = client_->Put("/v1/cameras/cell-7", body.dump(), "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 201) << put->body;
  EXPECT_EQ(json::parse(put->body)["mapping"], "scale");

  CellChessboard board;
  board.cols = 11;
  board.rows = 8;
  board.square_mm = 30;
  board.X_TB =
      Eigen::Translation3d(-160, 110, 0) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ());
  CellScene scene;
  scene.chessboard = board;
  scene.gradient_per_mm = {3e-4, 1e-4};
  const testing::CellFrame frame = testing::RenderCellFrame(camera, scene, {});
  auto res = client_->Post("/v1/cameras/cell-7/calibrate?cols=11&rows=8&square_mm=30",
                           Png(frame.image), "image/png");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json calibrated = json::parse(res->body);
  EXPECT_EQ(calibrated["mapping"], "perspective");
  EXPECT_EQ(calibrated["fit"]["method"], "chessboard_pose");
  EXPECT_EQ(calibrated["fit"]["corners"], 88);
  EXPECT_LT(calibrated["fit"]["rms_px"].get<double>(), 0.3);
  ExpectCornerResiduals(calibrated["fit"], 11 * 8);
  // The first corner found is the table's origin, projected within a pixel of it.
  const Eigen::Vector2d origin_px(calibrated["fit"]["origin_px"][0].get<double>(),
                                  calibrated["fit"]["origin_px"][1].get<double>());
  EXPECT_NEAR(calibrated["fit"]["corners_px"][0][0].get<double>(), origin_px.x(), 1e-9);
  EXPECT_NEAR(calibrated["fit"]["projected_px"][0][1].get<double>(), origin_px.y(), 1.0);

  // GET shows the pose, the model it implies and how it was measured; lens and T_cam_table stay.
  const json shown = json::parse(client_->Get("/v1/cameras/cell-7")->body);
  EXPECT_EQ(shown["mapping"], "perspective");
  EXPECT_FALSE(shown.contains("mm_per_px"));
  const Eigen::Isometry3d X_CT = IsometryOf(shown["X_CT"]);
  const Eigen::Isometry3d expected = camera.X_CT * board.X_TB;
  EXPECT_LT((X_CT.translation() - expected.translation()).norm(), 1.0);
  EXPECT_LT(Eigen::AngleAxisd(X_CT.linear().transpose() * expected.linear()).angle() * 180 / M_PI,
            0.1);
  EXPECT_NEAR(shown["height_mm"].get<double>(), 900, 1.0);
  EXPECT_NEAR(shown["camera_model"]["height_mm"].get<double>(), 900, 1.0);
  EXPECT_NEAR(shown["camera_model"]["tilt_deg"].get<double>(), 12, 0.1);
  EXPECT_EQ(shown["T_cam_table"][0][3], 250.0);
  EXPECT_EQ(shown["intrinsics"]["fx"], 1195.0);
  const json& table = shown["calibration_report"]["table"];
  EXPECT_EQ(table["method"], "chessboard_pose");
  EXPECT_EQ(table["pattern"]["square_mm"], 30.0);
  EXPECT_EQ(table["frame"]["width"], 1280);
  EXPECT_LT(table["rms_px"].get<double>(), 0.3);
  EXPECT_LT(table["max_px"].get<double>(), 1.0);
  EXPECT_LT(table["rms_mm"].get<double>(), 0.3);
  EXPECT_EQ(table["stale"], false);
  ExpectCornerResiduals(table, 11 * 8);  // the camera page draws them later
  EXPECT_TRUE(shown["calibration_report"]["intrinsics"].is_null());

  // The pose survives a PUT of what GET showed with a new polarity; a new lens makes it stale.
  json edited = shown;
  edited["polarity"] = "dark_on_light";
  auto same = client_->Put("/v1/cameras/cell-7", edited.dump(), "application/json");
  ASSERT_EQ(same->status, 200) << same->body;
  EXPECT_EQ(json::parse(same->body)["calibration_report"]["table"]["stale"], false);
  edited["distortion"][0] = -0.2;
  auto relensed = client_->Put("/v1/cameras/cell-7", edited.dump(), "application/json");
  ASSERT_EQ(relensed->status, 200) << relensed->body;
  EXPECT_EQ(json::parse(relensed->body)["calibration_report"]["table"]["stale"], true);

  // Bad frames and parameters.
  const vision::GrayImage blank(1280, 960, 180);
  const json missing =
      Problem(client_->Post("/v1/cameras/cell-7/calibrate?cols=11&rows=8&square_mm=30", Png(blank),
                            "image/png"),
              422, "chessboard_not_found");
  EXPECT_NE(missing["detail"].get<std::string>().find("11 x 8"), std::string::npos);
  Problem(client_->Post("/v1/cameras/cell-7/calibrate?cols=11&rows=8&square_mm=30", "no image",
                        "image/png"),
          422, "undecodable_frame");
  Problem(
      client_->Post("/v1/cameras/cell-7/calibrate?cols=11&rows=8", Png(frame.image), "image/png"),
      400, "square_mm");
  Problem(client_->Post("/v1/cameras/cell-7/calibrate?cols=11&rows=8&square_mm=30&mapping=affine",
                        Png(frame.image), "image/png"),
          400, "mapping");
  Problem(client_->Post("/v1/cameras/nope/calibrate?cols=11&rows=8&square_mm=30", Png(frame.image),
                        "image/png"),
          404, "camera_not_found");
  // Without intrinsics a perspective calibration is refused; a homography is fitted instead.
  auto plain =
      client_->Put("/v1/cameras/plain", json({{"mm_per_px", 1}, {"origin_px", {0, 0}}}).dump(),
                   "application/json");
  ASSERT_EQ(plain->status, 201);
  Problem(
      client_->Post("/v1/cameras/plain/calibrate?cols=11&rows=8&square_mm=30&mapping=perspective",
                    Png(frame.image), "image/png"),
      400, "intrinsics");
  auto homography = client_->Post("/v1/cameras/plain/calibrate?cols=11&rows=8&square_mm=30",
                                  Png(frame.image), "image/png");
  ASSERT_EQ(homography->status, 200) << homography->body;
  EXPECT_EQ(json::parse(homography->body)["mapping"], "homography");
  EXPECT_EQ(json::parse(homography->body)["calibration_report"]["table"]["method"], "chessboard");
  // A homography's corners too: the distortion it does not model shows in the residuals.
  const json homography_fit = json::parse(homography->body)["fit"];
  ExpectCornerResiduals(homography_fit, 11 * 8);
  EXPECT_GT(homography_fit["max_px"].get<double>(), 3 * calibrated["fit"]["max_px"].get<double>());
}

TEST_F(CameraServerTest, SeveralChessboardFramesCalibrateTheLens) {
  // A 640 x 480 camera and six views of a board from around it.
  CellCamera camera;
  camera.width_px = 640;
  camera.height_px = 480;
  camera.intrinsics = {610, 608, 322.4, 236.9};
  camera.distortion = {-0.2, 0.03, 0, 0, 0};
  CellChessboard board;
  board.cols = 9;
  board.rows = 6;
  board.square_mm = 30;
  board.X_TB = Eigen::Translation3d(-120, 75, 0) * Eigen::Isometry3d::Identity();
  CellScene scene;
  scene.chessboard = board;
  httplib::MultipartFormDataItems frames;
  const double tilts[] = {0, 28, 32, 25, 35, 30};
  for (int v = 0; v < 6; ++v) {
    camera.X_CT =
        CameraOverTable(520 + 20 * (v % 3), tilts[v], 60.0 * v + 15, {0, 0}, (v % 3 - 1) * 10.0);
    testing::CellImaging imaging;
    imaging.seed = static_cast<std::uint32_t>(v + 1);
    frames.push_back({"frame", Png(testing::RenderCellFrame(camera, scene, imaging).image),
                      "view" + std::to_string(v) + ".png", "image/png"});
  }
  auto put =
      client_->Put("/v1/cameras/lens-1", json({{"mm_per_px", 1}, {"origin_px", {320, 240}}}).dump(),
                   "application/json");
  ASSERT_EQ(put->status, 201);

  auto res =
      client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30", frames);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json shown = json::parse(client_->Get("/v1/cameras/lens-1")->body);
  EXPECT_NEAR(shown["intrinsics"]["fx"].get<double>() / 610, 1, 0.01);
  EXPECT_NEAR(shown["intrinsics"]["fy"].get<double>() / 608, 1, 0.01);
  ASSERT_EQ(shown["distortion"].size(), 5u);
  EXPECT_NEAR(shown["distortion"][0].get<double>(), -0.2, 0.02);
  const json& lens = shown["calibration_report"]["intrinsics"];
  EXPECT_EQ(lens["method"], "chessboards");
  EXPECT_EQ(lens["frame"]["width"], 640);
  EXPECT_LT(lens["rms_px"].get<double>(), 0.3);
  ASSERT_EQ(lens["frames"].size(), 6u);
  EXPECT_EQ(lens["frames"][2]["name"], "view2.png");
  EXPECT_GT(lens["frames"][2]["tilt_deg"].get<double>(), 25);
  EXPECT_GT(lens["std_dev"]["fx"].get<double>(), 0);
  // Each view's corners, found and projected through the new lens at the view's board pose:
  // their RMS is the view's (OpenCV's, from single-precision corners).
  for (const json& view : lens["frames"]) {
    ASSERT_EQ(view["corners_px"].size(), 9u * 6) << view.dump();
    ASSERT_EQ(view["projected_px"].size(), 9u * 6);
    double sum = 0;
    for (const json& e : view["residuals_px"]) sum += e.get<double>() * e.get<double>();
    EXPECT_NEAR(std::sqrt(sum / (9 * 6)), view["rms_px"].get<double>(), 1e-3) << view["name"];
  }
  EXPECT_EQ(shown["mapping"], "scale");  // the table mapping is not this route's

  // The camera's pose then, from one of the frames: the lens's frame size is enforced.
  auto posed = client_->Post("/v1/cameras/lens-1/calibrate?cols=9&rows=6&square_mm=30",
                             frames[0].content, "image/png");
  ASSERT_EQ(posed->status, 200) << posed->body;
  EXPECT_EQ(json::parse(posed->body)["mapping"], "perspective");
  EXPECT_FALSE(json::parse(posed->body)["calibration_report"]["intrinsics"].is_null());
  Problem(client_->Post("/v1/cameras/lens-1/calibrate?cols=9&rows=6&square_mm=30",
                        Png(vision::GrayImage(1280, 960, 128)), "image/png"),
          422, "frame_size");

  // A frame without the board is named; so is one that is not an image, or of another size.
  httplib::MultipartFormDataItems bad = frames;
  bad[3].content = Png(vision::GrayImage(640, 480, 200));
  json problem = Problem(
      client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30", bad), 422,
      "chessboard_not_found");
  EXPECT_EQ(problem["frame"], 3);
  EXPECT_EQ(problem["frame_name"], "view3.png");
  bad = frames;
  bad[1].content = "not a png";
  problem = Problem(
      client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30", bad), 422,
      "undecodable_frame");
  EXPECT_EQ(problem["frame"], 1);
  bad = frames;
  bad[4].content = Png(vision::GrayImage(320, 240, 200));
  problem = Problem(
      client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30", bad), 422,
      "frame_size");
  EXPECT_EQ(problem["frame_name"], "view4.png");
  // Too few frames, a body that is not multipart, a bad model, an unknown camera.
  const httplib::MultipartFormDataItems two(frames.begin(), frames.begin() + 2);
  Problem(client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30", two),
          400, "views");
  Problem(client_->Post("/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30",
                        frames[0].content, "image/png"),
          415, "multipart_required");
  Problem(client_->Post(
              "/v1/cameras/lens-1/intrinsics/calibrate?cols=9&rows=6&square_mm=30&coefficients=6",
              frames),
          400, "coefficients");
  Problem(client_->Post("/v1/cameras/nope/intrinsics/calibrate?cols=9&rows=6&square_mm=30", frames),
          404, "camera_not_found");
}

}  // namespace
}  // namespace posedb
