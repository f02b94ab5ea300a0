// Cameras and matching through the real `posedb serve` and `posedb match`: real HTTP, a
// temporary database, frames synthesized from the same renders the server computes.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <thread>

// Eigen (through the synthetic frames) before httplib.
#include "core/png.h"
#include "tests/support/job_wait.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"
#include "tests/vision/synthetic.h"
#include "vision/frame_io.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

namespace posedb {
namespace {

using nlohmann::json;
using testing::ServerProcess;
using testing::WaitForJob;

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr double kMmPerPx = 0.25;

void ExpectProblem(const httplib::Result& res, int status, const std::string& type_part) {
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json") << res->body;
  const json problem = json::parse(res->body);
  EXPECT_EQ(problem["status"], status);
  EXPECT_NE(problem["type"].get<std::string>().find(type_part), std::string::npos) << res->body;
}

std::string Png(const core::GrayImage& image) { return *core::EncodePng(image); }

std::string Jpeg(const vision::GrayImage& image, int quality) {
  const cv::Mat mat(image.height, image.width, CV_8UC1,
                    const_cast<std::uint8_t*>(image.pixels.data()));
  std::vector<uchar> bytes;
  cv::imencode(".jpg", mat, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  return std::string(bytes.begin(), bytes.end());
}

class MatchServerTest : public ::testing::Test {
 protected:
  // The L bracket rendered here exactly as the server renders it, uploaded and computed.
  static void SetUpTestSuite() {
    part_ = new testing::RenderedPart(testing::RenderMesh(testing::LBracket(50, 30, 5, 20)));
  }
  static void TearDownTestSuite() {
    delete part_;
    part_ = nullptr;
  }

  void Start(const std::vector<std::pair<const char*, const char*>>& env = {}) {
    for (const auto& [name, value] : env) setenv(name, value, 1);
    server_ = std::make_unique<ServerProcess>(db_);
    for (const auto& [name, value] : env) unsetenv(name);
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(60, 0);
  }

  void SetUp() override { db_ = dir_.File("posedb.sqlite"); }

  std::string UploadBracket() {
    // Quasi-static probabilities: the pose indices are then those of the test's own analysis
    // (part_), which a landing estimate would re-sort.
    auto res = client_->Post("/v1/models?name=bracket&unit=mm&probability=quasi-static",
                             testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20)),
                             "application/octet-stream");
    EXPECT_TRUE(res);
    const json created = json::parse(res->body);
    EXPECT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
    return created["model"]["id"];
  }

  void CreateCamera(const std::string& id = "cell-1") {
    const json body = {{"id", id},
                       {"name", "cell one"},
                       {"mm_per_px", kMmPerPx},
                       {"origin_px", {kWidth / 2.0, kHeight / 2.0}}};
    auto res = client_->Post("/v1/cameras", body.dump(), "application/json");
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 201) << res->body;
  }

  // The rest of the frame: one L bracket lying on its `k`-th L-shaped face.
  int FlatPose(int k) const {
    int seen = 0;
    for (size_t i = 0; i < part_->pose_renders.size(); ++i) {
      const auto& mask = part_->pose_renders[i].mask;
      const double px = part_->pose_renders[i].px_per_mm;
      int covered = 0;
      for (auto v : mask.pixels) covered += v != 0;
      if (std::abs(covered / (px * px) - 375) < 5 && seen++ == k) return static_cast<int>(i);
    }
    ADD_FAILURE() << "no flat pose";
    return 0;
  }

  vision::GrayImage Frame(int pose, double x, double y, double theta_deg, int w = kWidth,
                          int h = kHeight, int copies = 1) const {
    const vision::CameraModel camera = testing::ScaleCamera(kMmPerPx, w, h);
    testing::FrameStyle style;
    style.noise_sigma = 2;
    std::vector<testing::Placement> placements;
    for (int k = 0; k < copies; ++k) {
      placements.push_back(
          {pose, x + 70.0 * (k % 6), y + 60.0 * (k / 6), theta_deg * M_PI / 180, 1});
    }
    return testing::SynthesizeFrame(w, h, camera, *part_, placements, style, 7);
  }

  static testing::RenderedPart* part_;
  testing::TempDir dir_;
  std::string db_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<httplib::Client> client_;
};

testing::RenderedPart* MatchServerTest::part_ = nullptr;

TEST_F(MatchServerTest, CamerasAreCreatedReadReplacedAndDeleted) {
  Start();
  CreateCamera("cell-1");
  auto again = client_->Post(
      "/v1/cameras", json({{"id", "cell-1"}, {"mm_per_px", 1}, {"origin_px", {0, 0}}}).dump(),
      "application/json");
  ExpectProblem(again, 409, "camera_exists");
  const json camera = json::parse(client_->Get("/v1/cameras/cell-1")->body);
  EXPECT_EQ(camera["id"], "cell-1");
  EXPECT_EQ(camera["name"], "cell one");
  EXPECT_DOUBLE_EQ(camera["mm_per_px"].get<double>(), kMmPerPx);
  EXPECT_EQ(camera["origin_px"], json({320.0, 240.0}));
  EXPECT_EQ(camera["T_cam_table"][0], json({1.0, 0.0, 0.0, 0.0}));
  EXPECT_EQ(camera["polarity"], "auto");
  EXPECT_TRUE(camera["background"].is_null());
  EXPECT_EQ(json::parse(client_->Get("/v1/cameras")->body)["cameras"].size(), 1u);

  // Replaced by a homography fitted to point pairs (0.5 mm per px, rotated 90 degrees).
  json points = json::array();
  for (double u : {0.0, 400.0, 800.0}) {
    for (double v : {0.0, 300.0, 600.0}) {
      points.push_back({{"px", {u, v}}, {"mm", {0.5 * v, 0.5 * u}}});
    }
  }
  auto put =
      client_->Put("/v1/cameras/cell-1", json({{"points", points}, {"height_mm", 900}}).dump(),
                   "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 200) << put->body;
  const json replaced = json::parse(put->body);
  EXPECT_LT(replaced["fit"]["rms_mm"].get<double>(), 1e-6);
  EXPECT_EQ(replaced["fit"]["points"], 9);
  EXPECT_NEAR(replaced["homography"][0][1].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(replaced["homography"][1][0].get<double>(), 0.5, 1e-9);
  EXPECT_EQ(replaced["height_mm"], 900.0);
  EXPECT_EQ(replaced["name"], "cell one");

  ExpectProblem(
      client_->Put("/v1/cameras/cell-1", json({{"mm_per_px", -1}, {"origin_px", {0, 0}}}).dump(),
                   "application/json"),
      400, "mm_per_px");
  ExpectProblem(client_->Post("/v1/cameras", "{not json", "application/json"), 400, "body");
  ExpectProblem(
      client_->Post("/v1/cameras", json({{"points", json::array()}}).dump(), "application/json"),
      400, "points");
  // A background frame (the empty table) is stored with the camera, and can go again.
  const vision::GrayImage table(kWidth, kHeight, 190);
  auto background = client_->Put("/v1/cameras/cell-1/background", Png(table), "image/png");
  ASSERT_TRUE(background);
  ASSERT_EQ(background->status, 200) << background->body;
  EXPECT_EQ(json::parse(background->body)["background"]["width"], kWidth);
  ExpectProblem(client_->Put("/v1/cameras/cell-1/background", "no image", "image/png"), 422,
                "undecodable_frame");
  EXPECT_EQ(client_->Delete("/v1/cameras/cell-1/background")->status, 204);
  EXPECT_TRUE(json::parse(client_->Get("/v1/cameras/cell-1")->body)["background"].is_null());
  ExpectProblem(client_->Delete("/v1/cameras/cell-1/background"), 404, "background");

  auto removed = client_->Delete("/v1/cameras/cell-1");
  ASSERT_TRUE(removed);
  EXPECT_EQ(removed->status, 204);
  ExpectProblem(client_->Get("/v1/cameras/cell-1"), 404, "camera");
  ExpectProblem(client_->Delete("/v1/cameras/cell-1"), 404, "camera");
}

TEST_F(MatchServerTest, FramesAreMatchedOverHttpAndOffline) {
  Start();
  const std::string model = UploadBracket();
  CreateCamera();
  const json index = json::parse(client_->Get("/v1/models/" + model + "/match-index")->body);
  ASSERT_EQ(index["poses"].size(), part_->pose_renders.size());
  const int pose = FlatPose(0);
  const int mirror = FlatPose(1);
  const json& pose_json = index["poses"][static_cast<size_t>(pose)];
  EXPECT_EQ(pose_json["mirror_images"],
            json({part_->pose_renders[static_cast<size_t>(mirror)].pose_index}));
  EXPECT_TRUE(pose_json["indistinguishable"].empty());

  const vision::GrayImage frame = Frame(pose, 12.5, -7.25, 33);
  auto res = client_->Post("/v1/match?camera=cell-1&model=" + model, Png(frame), "image/png");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json result = json::parse(res->body);
  ASSERT_EQ(result["parts"].size(), 1u) << res->body;
  const json& p = result["parts"][0];
  EXPECT_EQ(p["model_id"], model);
  EXPECT_EQ(p["pose_index"], part_->pose_renders[static_cast<size_t>(pose)].pose_index);
  EXPECT_NEAR(p["x_mm"].get<double>(), 12.5, 0.025);
  EXPECT_NEAR(p["y_mm"].get<double>(), -7.25, 0.025);
  EXPECT_NEAR(p["theta_deg"].get<double>(), 33, 0.05);
  EXPECT_EQ(p["symmetry_order"], 1);
  EXPECT_FALSE(p["ambiguous"].get<bool>());
  EXPECT_TRUE(p["ambiguous_with"].empty());
  EXPECT_GT(p["margin"].get<double>(), 0.3);
  // T_world takes the model's centre of mass to (x, y, its height) on the table.
  const json mass = json::parse(client_->Get("/v1/models/" + model)->body)["mass"];
  Eigen::Vector4d com(mass["center_of_mass_mm"][0], mass["center_of_mass_mm"][1],
                      mass["center_of_mass_mm"][2], 1);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = p["T_world"][r][c];
  }
  const Eigen::Vector4d com_W = T * com;
  EXPECT_NEAR(com_W.x(), 12.5, 0.025);
  EXPECT_NEAR(com_W.y(), -7.25, 0.025);
  EXPECT_GT(com_W.z(), 1.0);
  EXPECT_EQ(p["bbox_px"].size(), 4u);
  for (const char* stage :
       {"read", "wait", "decode", "outline", "segment", "measure", "classify", "total"}) {
    EXPECT_TRUE(result["timing_ms"].contains(stage)) << stage;
  }
  // The model's outline through the camera: a closed polygon in frame pixels around the part,
  // its bounding box the part's within a pixel or two, its area the part's. (An L's bbox
  // centre and centroid lie outside it: the corner of the L is tested instead.)
  ASSERT_TRUE(p.contains("outline_px")) << res->body;
  const json& outline = p["outline_px"];
  ASSERT_GE(outline.size(), 4u);
  EXPECT_LE(outline.size(), 200u);
  std::vector<cv::Point2f> polygon;
  for (const json& q : outline) polygon.emplace_back(q[0].get<float>(), q[1].get<float>());
  float u0 = polygon[0].x, v0 = polygon[0].y, u1 = u0, v1 = v0;
  for (const cv::Point2f& q : polygon) {
    u0 = std::min(u0, q.x), v0 = std::min(v0, q.y), u1 = std::max(u1, q.x), v1 = std::max(v1, q.y);
  }
  const json& bbox = p["bbox_px"];
  EXPECT_NEAR(u0, bbox[0].get<double>(), 2.0);
  EXPECT_NEAR(v0, bbox[1].get<double>(), 2.0);
  EXPECT_NEAR(u1 - u0, bbox[2].get<double>(), 3.0);
  EXPECT_NEAR(v1 - v0, bbox[3].get<double>(), 3.0);
  EXPECT_NEAR(cv::contourArea(polygon) * kMmPerPx * kMmPerPx, 375, 375 * 0.03);  // the L face
  // It encloses the part: the frame's pixels far from the table's grey lie inside it (or
  // within a pixel of it), and those well inside it are the part's.
  std::vector<std::uint8_t> grey(frame.pixels.begin(), frame.pixels.end());
  std::nth_element(grey.begin(), grey.begin() + grey.size() / 2, grey.end());
  const int table_grey = grey[grey.size() / 2];
  int part_px = 0, part_enclosed = 0, inner_px = 0, inner_part = 0;
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const bool part = std::abs(frame.at(u, v) - table_grey) > 40;
      const double d = cv::pointPolygonTest(polygon, cv::Point2f(u + 0.5f, v + 0.5f), true);
      part_px += part;
      part_enclosed += part && d > -1;
      inner_px += d > 1.5;
      inner_part += part && d > 1.5;
    }
  }
  ASSERT_GT(part_px, 1000);
  EXPECT_GT(part_enclosed, 0.99 * part_px);
  EXPECT_GT(inner_part, 0.99 * inner_px);
  // outline=0 leaves it out.
  auto plain =
      client_->Post("/v1/match?camera=cell-1&outline=0&model=" + model, Png(frame), "image/png");
  ASSERT_EQ(plain->status, 200) << plain->body;
  const json plain_result = json::parse(plain->body);
  EXPECT_FALSE(plain_result["parts"][0].contains("outline_px"));
  EXPECT_FALSE(plain_result["timing_ms"].contains("outline"));
  ExpectProblem(client_->Post("/v1/match?camera=cell-1&outline=maybe", Png(frame), "image/png"),
                400, "outline");

  // The same frame as JPEG, as raw gray, and against every model at once.
  auto jpeg = client_->Post("/v1/match?camera=cell-1", Jpeg(frame, 95), "image/jpeg");
  ASSERT_EQ(jpeg->status, 200) << jpeg->body;
  const json jp = json::parse(jpeg->body)["parts"][0];
  EXPECT_EQ(jp["pose_index"], p["pose_index"]);
  EXPECT_NEAR(jp["x_mm"].get<double>(), 12.5, 0.05);
  const std::string raw(frame.pixels.begin(), frame.pixels.end());
  auto raw_res = client_->Post("/v1/match?camera=cell-1&width=640&height=480", raw,
                               "application/octet-stream");
  ASSERT_EQ(raw_res->status, 200) << raw_res->body;
  EXPECT_EQ(json::parse(raw_res->body)["parts"][0]["x_mm"], p["x_mm"]);

  // Offline, from the database the server wrote (its stored index is used).
  const size_t log_before = server_->Log().size();
  server_.reset();
  const std::string path = dir_.File("frame.png");
  testing::WriteFileBytes(path, Png(frame));
  const auto cli = testing::RunCommand(
      {testing::PosedbBinary(), "match", "--db", db_, "--camera", "cell-1", path, "--json"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const json offline = json::parse(cli.out);
  ASSERT_EQ(offline["parts"].size(), 1u);
  EXPECT_EQ(offline["parts"][0]["pose_index"], p["pose_index"]);
  EXPECT_EQ(offline["parts"][0]["x_mm"], p["x_mm"]);
  EXPECT_EQ(offline["parts"][0]["theta_deg"], p["theta_deg"]);
  const auto text = testing::RunCommand(
      {testing::PosedbBinary(), "match", "--db", db_, "--camera", "cell-1", path});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("pose " + std::to_string(p["pose_index"].get<int>())), std::string::npos);
  const auto unknown = testing::RunCommand(
      {testing::PosedbBinary(), "match", "--db", db_, "--camera", "nope", path});
  EXPECT_EQ(unknown.exit_code, 1);

  // Restarted, the server loads the stored index instead of building it again.
  Start();
  auto again = client_->Post("/v1/match?camera=cell-1&model=" + model, Png(frame), "image/png");
  ASSERT_EQ(again->status, 200) << again->body;
  EXPECT_EQ(json::parse(again->body)["parts"][0]["x_mm"], p["x_mm"]);
  EXPECT_EQ(server_->Log().find("poses built in", log_before), std::string::npos)
      << server_->Log().substr(log_before);

  // A deleted model stops matching at once (its change event drops its index).
  ASSERT_EQ(client_->Delete("/v1/models/" + model)->status, 204);
  EXPECT_EQ(
      client_->Post("/v1/match?camera=cell-1&model=" + model, Png(frame), "image/png")->status,
      404);
  auto all = client_->Post("/v1/match?camera=cell-1", Png(frame), "image/png");
  ASSERT_EQ(all->status, 200);
  EXPECT_TRUE(json::parse(all->body)["parts"].empty());
}

// Changes made through the API reach the match service by its change events, not its poll
// (every 5 s): the first match after a poses job finished, a camera was recalibrated, a
// background set, or a camera deleted sees the change, with no wait in between.
TEST_F(MatchServerTest, ChangesReachTheVeryNextMatch) {
  Start();
  const std::string model = UploadBracket();
  CreateCamera();
  // The index the poses job stored is used as it is: the server builds none from the PNGs.
  const vision::GrayImage frame = Frame(FlatPose(0), 12.5, -7.25, 33);
  auto first = client_->Post("/v1/match?camera=cell-1&model=" + model, Png(frame), "image/png");
  ASSERT_EQ(first->status, 200) << first->body;
  ASSERT_EQ(json::parse(first->body)["parts"].size(), 1u) << first->body;
  EXPECT_NEAR(json::parse(first->body)["parts"][0]["x_mm"].get<double>(), 12.5, 0.025);
  EXPECT_EQ(server_->Log().find("poses built in"), std::string::npos) << server_->Log();

  // Recalibrated: the origin 40 px to the right moves the part 10 mm to the left.
  const json moved = {{"mm_per_px", kMmPerPx}, {"origin_px", {kWidth / 2.0 + 40, kHeight / 2.0}}};
  ASSERT_EQ(client_->Put("/v1/cameras/cell-1", moved.dump(), "application/json")->status, 200);
  auto next = client_->Post("/v1/match?camera=cell-1", Png(frame), "image/png");
  ASSERT_EQ(next->status, 200) << next->body;
  ASSERT_EQ(json::parse(next->body)["parts"].size(), 1u) << next->body;
  EXPECT_NEAR(json::parse(next->body)["parts"][0]["x_mm"].get<double>(), 2.5, 0.025);

  // A background equal to the frame leaves nothing to find; removed, the part is back.
  ASSERT_EQ(client_->Put("/v1/cameras/cell-1/background", Png(frame), "image/png")->status, 200);
  auto empty = client_->Post("/v1/match?camera=cell-1", Png(frame), "image/png");
  ASSERT_EQ(empty->status, 200) << empty->body;
  EXPECT_TRUE(json::parse(empty->body)["parts"].empty()) << empty->body;
  ASSERT_EQ(client_->Delete("/v1/cameras/cell-1/background")->status, 204);
  auto back = client_->Post("/v1/match?camera=cell-1", Png(frame), "image/png");
  ASSERT_EQ(back->status, 200) << back->body;
  EXPECT_EQ(json::parse(back->body)["parts"].size(), 1u) << back->body;

  // Deleted, the camera is gone for the next match.
  ASSERT_EQ(client_->Delete("/v1/cameras/cell-1")->status, 204);
  ExpectProblem(client_->Post("/v1/match?camera=cell-1", Png(frame), "image/png"), 404, "camera");
}

TEST_F(MatchServerTest, BadFramesAndUnknownIdsGetTheirStatusCodes) {
  Start({{"POSEDB_MATCH_MAX_FRAME_MB", "1"}});
  const std::string model = UploadBracket();
  CreateCamera();
  const std::string png = Png(Frame(FlatPose(0), 0, 0, 0));
  ExpectProblem(client_->Post("/v1/match?camera=cell-1", "this is no image", "image/png"), 422,
                "undecodable_frame");
  ExpectProblem(client_->Post("/v1/match?camera=cell-1&width=640&height=480",
                              std::string(1000, 'x'), "application/octet-stream"),
                422, "bad_frame_size");
  ExpectProblem(client_->Post("/v1/match?camera=cell-9", png, "image/png"), 404, "camera");
  ExpectProblem(client_->Post("/v1/match?camera=cell-1&model=m_0000000000000000", png, "image/png"),
                404, "model");
  ExpectProblem(client_->Post("/v1/match", png, "image/png"), 400, "camera");
  ExpectProblem(client_->Post("/v1/match?camera=cell-1&max_parts=0", png, "image/png"), 400,
                "max_parts");
  ExpectProblem(client_->Post("/v1/match?camera=cell-1&polarity=sideways", png, "image/png"), 400,
                "polarity");
  // Over POSEDB_MATCH_MAX_FRAME_MB in chunks (a declared length over it is the request
  // firewall's, tests/server/server_test.cc).
  const std::string big(std::size_t{3} << 20, '\0');
  std::size_t sent = 0;
  ExpectProblem(client_->Post(
                    "/v1/match?camera=cell-1",
                    [&](size_t, httplib::DataSink& sink) {
                      if (sent >= big.size()) {
                        sink.done();
                        return true;
                      }
                      sink.write(big.data() + sent, 64 << 10);
                      sent += 64 << 10;
                      return true;
                    },
                    "application/octet-stream"),
                413, "frame_too_large");
  // And a good frame still matches on the same server.
  auto ok = client_->Post("/v1/match?camera=cell-1&model=" + model, png, "image/png");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
}

TEST_F(MatchServerTest, SaturatedMatchSlotsAnswer503WithRetryAfter) {
  Start({{"POSEDB_MATCH_SLOTS", "1"}, {"POSEDB_MATCH_QUEUE", "0"}});
  UploadBracket();
  CreateCamera("big");
  // A large frame of many parts keeps the one slot busy for a while.
  const std::string png = Png(Frame(FlatPose(0), -180, -120, 10, 2048, 1536, 24));
  std::atomic<int> ok{0}, refused{0}, other{0};
  std::atomic<bool> retry_after{true};
  std::vector<std::thread> clients;
  for (int k = 0; k < 12; ++k) {
    clients.emplace_back([&] {
      httplib::Client c("127.0.0.1", server_->port());
      c.set_read_timeout(60, 0);
      auto res = c.Post("/v1/match?camera=big", png, "image/png");
      if (res && res->status == 200) {
        ++ok;
      } else if (res && res->status == 503) {
        ++refused;
        if (res->get_header_value("Retry-After") != "1") retry_after = false;
      } else {
        ++other;
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_GE(ok.load(), 1);
  EXPECT_GE(refused.load(), 1);
  EXPECT_EQ(other.load(), 0);
  EXPECT_TRUE(retry_after.load());
}

TEST_F(MatchServerTest, ChessboardCalibratesACamera) {
  Start();
  CreateCamera("board");
  // A 7 x 5 inner-corner board of 10 mm squares seen at 4 px per mm.
  vision::GrayImage image(640, 480, 220);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const double x = (u + 0.5 - 100) / 40.0;  // squares
      const double y = (v + 0.5 - 80) / 40.0;
      if (x < 0 || y < 0 || x >= 8 || y >= 6) continue;
      if ((static_cast<int>(x) + static_cast<int>(y)) % 2 == 0) image.at(u, v) = 30;
    }
  }
  auto res = client_->Post("/v1/cameras/board/calibrate?cols=7&rows=5&square_mm=10", Png(image),
                           "image/png");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json camera = json::parse(res->body);
  EXPECT_EQ(camera["fit"]["corners"], 35);
  EXPECT_LT(camera["fit"]["rms_mm"].get<double>(), 0.02);
  EXPECT_NEAR(camera["fit"]["square_px"].get<double>(), 40, 0.1);
  // Per corner: as found, as the homography projects the board's corner, and their distance,
  // whose RMS is the report's rms_px; the camera keeps them in its calibration report.
  const json& fit = camera["fit"];
  ASSERT_EQ(fit["corners_px"].size(), 35u);
  ASSERT_EQ(fit["projected_px"].size(), 35u);
  ASSERT_EQ(fit["residuals_px"].size(), 35u);
  double sum = 0;
  for (const json& e : fit["residuals_px"]) sum += e.get<double>() * e.get<double>();
  EXPECT_NEAR(std::sqrt(sum / 35), fit["rms_px"].get<double>(), 1e-6);
  EXPECT_LT(fit["max_px"].get<double>(), 0.1);
  EXPECT_NEAR(fit["corners_px"][0][0].get<double>(), 140, 0.1);  // the origin corner
  EXPECT_NEAR(fit["corners_px"][1][0].get<double>(), 180, 0.1);  // along its row
  const json stored = json::parse(client_->Get("/v1/cameras/board")->body);
  EXPECT_EQ(stored["calibration_report"]["table"]["residuals_px"], fit["residuals_px"]);
  // The first inner corner (140, 120) is the origin; 0.25 mm per px, y up the image.
  const json& H = camera["homography"];
  EXPECT_NEAR(H[0][0].get<double>(), 0.25, 1e-3);
  EXPECT_NEAR(H[1][1].get<double>(), -0.25, 1e-3);
  EXPECT_NEAR(H[0][2].get<double>(), -0.25 * 140, 0.02);
  EXPECT_NEAR(H[1][2].get<double>(), 0.25 * 120, 0.02);
  ExpectProblem(client_->Post("/v1/cameras/board/calibrate?cols=9&rows=9&square_mm=10", Png(image),
                              "image/png"),
                422, "chessboard_not_found");
  ExpectProblem(client_->Post("/v1/cameras/board/calibrate?cols=7&rows=5", Png(image), "image/png"),
                400, "square_mm");
}

}  // namespace
}  // namespace posedb
