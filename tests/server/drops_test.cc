// Drop tests through the server: queued on a ready model, run by a worker, read back as JSON,
// CSV and the landing map; the real binary over HTTP.
#include <chrono>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

// Eigen (through shapes.h) before httplib (see server_test.cc).
#include "tests/support/job_wait.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

namespace posedb {
namespace {

using nlohmann::json;
using testing::ServerProcess;
using testing::WaitForJob;

void ExpectProblem(const httplib::Result& res, int status, const std::string& reason) {
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(json::parse(res->body)["type"], "urn:posedb:problem:" + reason) << res->body;
}

class DropsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.File("posedb.sqlite"));
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(60, 0);
  }

  // Uploads the mesh and waits for its poses; returns the model id.
  std::string ReadyModel(const std::string& stl) {
    auto res = client_->Post("/v1/models?name=part", stl, "application/octet-stream");
    EXPECT_TRUE(res && res->status == 202) << (res ? res->body : "no response");
    const json created = json::parse(res->body);
    EXPECT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
    return created["model"]["id"];
  }

  testing::TempDir dir_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<httplib::Client> client_;
};

// The CSV's data rows as kind,pose_index -> count.
std::map<std::string, int> CsvCounts(const std::string& csv) {
  std::map<std::string, int> counts;
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    if (cells.size() == 10) counts[cells[0] + "," + cells[1]] = std::stoi(cells[5]);
  }
  return counts;
}

TEST_F(DropsTest, ARunGivesTheResultItsCsvAndALandingMapAndEqualsTheCli) {
  const std::string stl = testing::EncodeBinaryStl(testing::Box(30, 20, 10));
  const std::string model = ReadyModel(stl);
  auto queued = client_->Post("/v1/models/" + model + "/drops", R"({"drops": 400, "seed": 7})",
                              "application/json");
  ASSERT_TRUE(queued);
  ASSERT_EQ(queued->status, 202) << queued->body;
  const json job = json::parse(queued->body)["job"];
  EXPECT_EQ(queued->get_header_value("Location"), "/v1/jobs/" + job["id"].get<std::string>());
  EXPECT_EQ(job["type"], "drops");
  EXPECT_EQ(job["params"]["drops"], 400);
  const json done = WaitForJob(*client_, job["id"]);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const std::string drop_id = done["result"]["drop_id"];

  auto got = client_->Get("/v1/drops/" + drop_id);
  ASSERT_TRUE(got);
  ASSERT_EQ(got->status, 200);
  const json result = json::parse(got->body);
  EXPECT_EQ(result["id"], drop_id);
  EXPECT_EQ(result["model_id"], model);
  EXPECT_EQ(result["drops"], 400);
  ASSERT_EQ(result["poses"].size(), 6u);
  EXPECT_EQ(result["type_ii"], 0);
  int landed = 0, largest_faces = 0;
  for (const json& pose : result["poses"]) {
    landed += pose["count"].get<int>();
    if (std::abs(pose["normal"][2].get<double>()) > 0.99) largest_faces += pose["count"].get<int>();
  }
  for (const json& cluster : result["unmatched"]) landed += cluster["count"].get<int>();
  EXPECT_EQ(landed, result["at_rest"].get<int>());
  // The 30 x 20 faces have the lowest centre of mass and the widest capture regions.
  EXPECT_GT(largest_faces, landed / 3);

  // The same seed offline, on however many threads the CLI picks: the same counts.
  const std::string mesh_path = dir_.File("box.stl");
  testing::WriteFileBytes(mesh_path, stl);
  const testing::CommandResult cli =
      testing::RunCommand({testing::PosedbBinary(), "drop", mesh_path, "--drops", "400", "--seed",
                           "7", "--json", "--threads", "1"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const json offline = json::parse(cli.out);
  ASSERT_EQ(offline["poses"].size(), result["poses"].size());
  for (size_t i = 0; i < result["poses"].size(); ++i) {
    EXPECT_EQ(offline["poses"][i]["count"], result["poses"][i]["count"]) << "pose " << i;
  }

  auto csv = client_->Get("/v1/drops/" + drop_id + ".csv");
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  const std::map<std::string, int> rows = CsvCounts(csv->body);
  EXPECT_EQ(rows.size(), 6 + result["unmatched"].size());
  for (const json& pose : result["poses"]) {
    EXPECT_EQ(rows.at("pose," + std::to_string(pose["pose_index"].get<int>())),
              pose["count"].get<int>());
  }

  auto landing = client_->Get("/v1/drops/" + drop_id + "/landing.png");
  ASSERT_TRUE(landing);
  ASSERT_EQ(landing->status, 200);
  EXPECT_EQ(landing->get_header_value("Content-Type"), "image/png");
  const std::vector<uchar> bytes(landing->body.begin(), landing->body.end());
  const cv::Mat picture = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(picture.empty());
  EXPECT_EQ(picture.cols, 960);  // two 480 px views
  // The landed faces are drawn in the heat scale's reds: strong red, little green and blue.
  int heat = 0;
  for (int v = 0; v < picture.rows; ++v) {
    for (int u = 0; u < picture.cols; ++u) {
      const cv::Vec3b bgr = picture.at<cv::Vec3b>(v, u);
      heat += bgr[2] > 90 && bgr[1] < 60 && bgr[0] < 70;
    }
  }
  EXPECT_GT(heat, picture.cols * picture.rows / 20);
  httplib::Headers cached = {{"If-None-Match", landing->get_header_value("ETag")}};
  auto again = client_->Get("/v1/drops/" + drop_id + "/landing.png", cached);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);

  auto list = client_->Get("/v1/models/" + model + "/drops");
  ASSERT_TRUE(list);
  const json runs = json::parse(list->body)["drops"];
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["id"], drop_id);
  EXPECT_EQ(runs[0]["links"]["csv"], "/v1/drops/" + drop_id + ".csv");
}

TEST_F(DropsTest, BadRequestsGetTheirStatus) {
  const std::string model = ReadyModel(testing::EncodeBinaryStl(testing::Box(30, 20, 10)));
  const std::string path = "/v1/models/" + model + "/drops";
  ExpectProblem(client_->Post("/v1/models/m_nope/drops", "{}", "application/json"), 404,
                "model_not_found");
  ExpectProblem(client_->Post(path, "{drops", "application/json"), 400, "body");
  ExpectProblem(client_->Post(path, R"({"drops": 0})", "application/json"), 400, "drops");
  ExpectProblem(client_->Post(path, R"({"drops": 2.5})", "application/json"), 400, "drops");
  ExpectProblem(client_->Post(path, R"({"restitution": 2})", "application/json"), 400,
                "restitution");
  ExpectProblem(client_->Post(path, R"({"gravity": 1})", "application/json"), 400, "unknown_field");
  ExpectProblem(client_->Post(path, "[1]", "application/json"), 400, "body");
  for (const std::string suffix : {"", ".csv", "/landing.png"}) {
    ExpectProblem(client_->Get("/v1/drops/d_nope" + suffix), 404, "drop_test_not_found");
  }
  // Nothing was queued by any of them.
  auto jobs = client_->Get("/v1/jobs?model_id=" + model);
  ASSERT_TRUE(jobs);
  EXPECT_EQ(json::parse(jobs->body)["jobs"].size(), 1u);  // the poses job
}

TEST(DropsQueueTest, AModelWithoutPosesCannotBeDropped) {
  testing::TempDir dir;
  ServerProcess idle(dir.File("idle.sqlite"), {"--workers", "0"});
  httplib::Client client("127.0.0.1", idle.port());
  auto res = client.Post("/v1/models", testing::EncodeBinaryStl(testing::Box(30, 20, 10)),
                         "application/octet-stream");
  ASSERT_TRUE(res);
  const std::string model = json::parse(res->body)["model"]["id"];
  ExpectProblem(client.Post("/v1/models/" + model + "/drops", "{}", "application/json"), 409,
                "model_not_ready");
}

TEST_F(DropsTest, LongRunsAreLimitedPerModelAndCancelWithoutAResult) {
  const std::string model = ReadyModel(testing::EncodeBinaryStl(testing::Box(30, 20, 10)));
  const std::string path = "/v1/models/" + model + "/drops";
  std::vector<std::string> jobs;
  for (int i = 0; i < 4; ++i) {
    auto res = client_->Post(path, R"({"drops": 1000000})", "application/json");
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 202) << res->body;
    jobs.push_back(json::parse(res->body)["job"]["id"]);
  }
  ExpectProblem(client_->Post(path, R"({"drops": 10})", "application/json"), 409,
                "drop_jobs_pending");
  // Cancel the first while it runs: it stops at its next progress report.
  ASSERT_EQ(WaitForJob(*client_, jobs[0], {"running"})["state"], "running");
  for (const std::string& job : jobs) ASSERT_TRUE(client_->Delete("/v1/jobs/" + job));
  for (const std::string& job : jobs) EXPECT_EQ(WaitForJob(*client_, job)["state"], "canceled");
  auto runs = client_->Get(path);
  ASSERT_TRUE(runs);
  EXPECT_TRUE(json::parse(runs->body)["drops"].empty());
  // The queue has room again.
  auto res = client_->Post(path, R"({"drops": 10})", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 202);
}

}  // namespace
}  // namespace posedb
