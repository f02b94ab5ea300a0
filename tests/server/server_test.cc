// posedb serve, run as a user runs it: the real binary on a free port with a temporary
// database, spoken to over HTTP.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

// Eigen (through shapes.h) before httplib: OpenSSL's headers, which httplib pulls in, define
// macros that break Eigen's templates when they come first.
#include "core/sha256.h"
#include "tests/support/cad_parts.h"
#include "tests/support/job_wait.h"
#include "tests/support/pose_share.h"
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

std::string BoxStl(double x = 30, double y = 20, double z = 10) {
  return testing::EncodeBinaryStl(testing::Box(x, y, z));
}

json Body(const httplib::Result& result) {
  EXPECT_TRUE(result) << "no response";
  return result ? json::parse(result->body) : json();
}

void ExpectProblem(const httplib::Result& res, int status, const std::string& detail_part) {
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json") << res->body;
  const json problem = json::parse(res->body);
  EXPECT_EQ(problem["status"], status);
  for (const char* key : {"type", "title", "detail"}) EXPECT_TRUE(problem.contains(key)) << key;
  EXPECT_NE(problem["detail"].get<std::string>().find(detail_part), std::string::npos)
      << problem.dump();
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = dir_.File("posedb.sqlite");
    server_ = std::make_unique<ServerProcess>(db_);
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(60, 0);
    client_->set_write_timeout(10, 0);
  }

  // Uploads `bytes` raw; returns the 202 body.
  json Upload(const std::string& bytes, const std::string& query = "name=part&unit=mm") {
    auto res = client_->Post("/v1/models?" + query, bytes, "application/octet-stream");
    EXPECT_TRUE(res);
    EXPECT_TRUE(res->status == 202 || res->status == 200) << res->body;
    return json::parse(res->body);
  }

  testing::TempDir dir_;
  std::string db_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<httplib::Client> client_;
};

// The upload's probability and protocol are the model's options; quasi-static gives the
// capture regions alone.
TEST_F(ServerTest, UploadChoosesTheProtocolOrQuasiStaticProbabilities) {
  auto res = client_->Post("/v1/models?name=box&probability=quasi-static", BoxStl(),
                           "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json quasi = json::parse(res->body);
  ASSERT_EQ(WaitForJob(*client_, quasi["job"]["id"])["state"], "succeeded");
  res = client_->Post("/v1/models?name=box&protocol=drop,height_mm:300,seed:2", BoxStl(),
                      "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;  // other options: another model
  const json drop = json::parse(res->body);
  ASSERT_EQ(WaitForJob(*client_, drop["job"]["id"])["state"], "succeeded");

  const std::string q_id = quasi["model"]["id"], d_id = drop["model"]["id"];
  const json q_model = Body(client_->Get("/v1/models/" + q_id));
  EXPECT_EQ(q_model["probability"], "quasi-static");
  EXPECT_TRUE(q_model["protocol"].is_null());
  EXPECT_TRUE(q_model["landing_estimate"].is_null());
  const json d_model = Body(client_->Get("/v1/models/" + d_id));
  EXPECT_EQ(d_model["probability"], "drop");
  EXPECT_EQ(d_model["protocol"]["height_mm"], 300);
  EXPECT_EQ(d_model["protocol"]["seed"], 2);
  EXPECT_EQ(d_model["options"]["protocol"], d_model["protocol"]);
  EXPECT_EQ(d_model["landing_estimate"]["drops"], 1000);  // the test server's cap
  const json q_poses = Body(client_->Get("/v1/models/" + q_id + "/poses"))["poses"];
  const json d_poses = Body(client_->Get("/v1/models/" + d_id + "/poses"))["poses"];
  ASSERT_EQ(q_poses.size(), 6u);
  ASSERT_EQ(d_poses.size(), 6u);
  double sum = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(q_poses[i]["probability"], q_poses[i]["probability_quasi_static"]);
    sum += d_poses[i]["probability"].get<double>();
    if (i > 0) {
      EXPECT_GE(d_poses[i - 1]["probability"].get<double>(),
                d_poses[i]["probability"].get<double>());
    }
  }
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

// protocol=toss,... and roll,...: the kind and all values stored with the model and read back,
// the kind's documented values where the query names none; a rolled thick coin ends on its rim
// more often than a dropped one (tests/physics/landing_estimate_test.cc), here through the
// poses job.
TEST_F(ServerTest, UploadTakesTossAndRollProtocolsAndTheJobUsesThem) {
  const std::string coin = testing::EncodeBinaryStl(testing::Cylinder(10, 14, 36));
  auto upload = [&](const std::string& protocol) {
    const json created = Upload(coin, "name=coin&protocol=" + protocol);
    EXPECT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
    const std::string id = created["model"]["id"];
    return std::pair<json, json>{Body(client_->Get("/v1/models/" + id)),
                                 Body(client_->Get("/v1/models/" + id + "/poses"))["poses"]};
  };
  const auto [toss, toss_poses] = upload("toss,height_mm:200,seed:4");
  EXPECT_EQ(toss["protocol"], json::parse(R"({"type": "toss", "height_mm": 200,
      "restitution": 0, "friction": 0.5, "max_spin_rad_s": 10, "horizontal_speed_mm_s": 1000,
      "seed": 4})"));
  EXPECT_EQ(toss["options"]["protocol"], toss["protocol"]);
  const auto [roll, roll_poses] = upload("roll");
  EXPECT_EQ(roll["protocol"], json::parse(R"({"type": "roll", "height_mm": 10,
      "restitution": 0, "friction": 0.8, "max_spin_rad_s": 60, "horizontal_speed_mm_s": 500,
      "seed": 1})"));
  const auto [drop, drop_poses] = upload("drop");
  EXPECT_EQ(drop["protocol"]["type"], "drop");
  const auto [drop_p, drop_hw] = testing::ProbabilityAlongZ(drop_poses);
  const auto [roll_p, roll_hw] = testing::ProbabilityAlongZ(roll_poses);
  EXPECT_GT(drop_p - roll_p, drop_hw + roll_hw) << drop_p << " " << roll_p;
  // Bad values name their key.
  ExpectProblem(
      client_->Post("/v1/models?protocol=roll,friction:-1", coin, "application/octet-stream"), 400,
      "friction");
  ExpectProblem(client_->Post("/v1/models?protocol=toss,spin:3", coin, "application/octet-stream"),
                400, "unknown key 'spin'");
  ExpectProblem(client_->Post("/v1/models?protocol=fling", coin, "application/octet-stream"), 400,
                "'drop', 'toss' or 'roll'");
}

TEST_F(ServerTest, RawUploadIsComputedAndItsPosesEqualTheCli) {
  const std::string stl = BoxStl();
  auto res = client_->Post("/v1/models?name=box&unit=mm", stl, "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  const std::string job_id = created["job"]["id"];
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/" + job_id);
  EXPECT_EQ(created["model"]["status"], "queued");
  EXPECT_EQ(created["job"]["type"], "poses");

  const json job = WaitForJob(*client_, job_id);
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_DOUBLE_EQ(job["progress"].get<double>(), 1.0);
  EXPECT_EQ(job["attempts"], 1);
  const std::string model_id = created["model"]["id"];
  const json model = Body(client_->Get("/v1/models/" + model_id));
  EXPECT_EQ(model["status"], "ready");
  EXPECT_EQ(model["pose_count"], 6);
  EXPECT_EQ(model["mesh"]["vertices"], 8);
  EXPECT_NEAR(model["mass"]["volume_mm3"].get<double>(), 6000, 1e-6);

  const json poses = Body(client_->Get("/v1/models/" + model_id + "/poses"));
  ASSERT_EQ(poses["poses"].size(), 6u);
  // The same file through the CLI gives the same poses (and the same landing estimate, under
  // the test server's deterministic stop: ServerProcess).
  const std::string path = dir_.File("box.stl");
  testing::WriteFileBytes(path, stl);
  const auto cli =
      testing::RunCommand({testing::PosedbBinary(), "poses", path, "--json", "--estimate-budget-s",
                           "0", "--estimate-max-drops", "1000"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const json cli_poses = json::parse(cli.out)["poses"];
  ASSERT_EQ(cli_poses.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    const json& api = poses["poses"][i];
    EXPECT_EQ(api["index"], cli_poses[i]["index"]);
    EXPECT_EQ(api["probability"], cli_poses[i]["probability"]);
    EXPECT_EQ(api["probability_quasi_static"], cli_poses[i]["probability_quasi_static"]);
    EXPECT_EQ(api["probability_ci95"], cli_poses[i]["probability_ci95"]);
    EXPECT_EQ(api["transform"], cli_poses[i]["transform"]);
    EXPECT_EQ(api["normal"], cli_poses[i]["normal"]);
    EXPECT_EQ(api["id"], model_id + "-p" + std::to_string(i));
  }
  const json one = Body(client_->Get("/v1/models/" + model_id + "/poses/3"));
  EXPECT_EQ(one["transform"], cli_poses[3]["transform"]);
}

TEST_F(ServerTest, EveryImageDecodesWithItsDeclaredSize) {
  const json created = Upload(testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20)));
  ASSERT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
  const std::string id = created["model"]["id"];
  const json poses = Body(client_->Get("/v1/models/" + id + "/poses"))["poses"];
  ASSERT_EQ(poses.size(), 5u);
  for (const json& pose : poses) {
    const json& render = pose["render"];
    EXPECT_GT(render["px_per_mm"].get<double>(), 0);
    for (const char* kind : {"shaded", "mask", "height", "bottom", "gap-low", "gap-high"}) {
      const std::string url = pose["images"][kind];
      auto res = client_->Get(url);
      ASSERT_TRUE(res);
      ASSERT_EQ(res->status, 200) << url;
      EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
      const std::vector<uchar> bytes(res->body.begin(), res->body.end());
      const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(image.empty()) << url;
      EXPECT_EQ(image.cols, render["width"]);
      EXPECT_EQ(image.rows, render["height"]);
      const bool heights = std::string(kind) != "shaded" && std::string(kind) != "mask";
      EXPECT_EQ(image.depth(), heights ? CV_16U : CV_8U) << kind;
      if (std::string(kind) == "mask") {
        // The mask is exact: 0 or 255, and the part covers some of it.
        EXPECT_EQ(cv::countNonZero(image == 0) + cv::countNonZero(image == 255),
                  image.rows * image.cols);
        EXPECT_GT(cv::countNonZero(image), 1000);
      }
      auto cached = client_->Get(url, {{"If-None-Match", res->get_header_value("ETag")}});
      ASSERT_TRUE(cached);
      EXPECT_EQ(cached->status, 304);
    }
  }
  for (const char* picture : {"/overview.png", "/contact-sheet.png"}) {
    auto res = client_->Get("/v1/models/" + id + picture);
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << picture;
    const std::vector<uchar> bytes(res->body.begin(), res->body.end());
    EXPECT_GT(cv::imdecode(bytes, cv::IMREAD_COLOR).cols, 200) << picture;
  }
}

TEST_F(ServerTest, MultipartUploadTakesNameAndFormatFromTheFile) {
  httplib::MultipartFormDataItems items = {{"file",
                                            testing::EncodeAsciiStl(testing::HexNut(13, 6.5, 8)),
                                            "nut-m8.stl", "application/octet-stream"}};
  auto res = client_->Post("/v1/models", items);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  EXPECT_EQ(created["model"]["name"], "nut-m8");
  EXPECT_EQ(created["model"]["format"], "stl");
  EXPECT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
  EXPECT_EQ(
      Body(client_->Get("/v1/models/" + created["model"]["id"].get<std::string>()))["pose_count"],
      8);
}

TEST_F(ServerTest, OriginalDownloadsByteForByteWithAStrongETag) {
  const std::string stl = BoxStl(12, 7, 3);
  const json created = Upload(stl);
  const std::string id = created["model"]["id"];
  auto res = client_->Get("/v1/models/" + id + "/mesh");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->body, stl);
  const std::string etag = res->get_header_value("ETag");
  // Appended piece by piece: GCC 12 at -O3 warns (-Wrestrict, a false positive) on
  // "literal" + std::string + "literal".
  std::string quoted_sha = "\"";
  quoted_sha += created["model"]["sha256"].get<std::string>();
  quoted_sha += '"';
  EXPECT_EQ(etag, quoted_sha);
  auto again = client_->Get("/v1/models/" + id + "/mesh", {{"If-None-Match", etag}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
}

// Every stored byte string has an immutable address, its SHA-256: the mesh and the pictures
// name it in Content-Location, and it serves the same bytes with a strong ETag, for good.
TEST_F(ServerTest, BlobsServeUploadsAndPicturesImmutablyByTheirSha256) {
  const std::string stl = BoxStl(12, 7, 3);
  const json created = Upload(stl);
  const std::string id = created["model"]["id"];
  const std::string sha256 = created["model"]["sha256"];
  EXPECT_EQ(sha256, core::Sha256Hex(stl));
  auto mesh = client_->Get("/v1/models/" + id + "/mesh");
  ASSERT_TRUE(mesh);
  const std::string blob_url = mesh->get_header_value("Content-Location");
  EXPECT_EQ(blob_url, "/v1/blobs/" + sha256);
  auto blob = client_->Get(blob_url);
  ASSERT_TRUE(blob);
  ASSERT_EQ(blob->status, 200) << blob->body;
  EXPECT_EQ(blob->body, stl);
  EXPECT_EQ(blob->get_header_value("Content-Type"), "application/octet-stream");
  EXPECT_EQ(blob->get_header_value("Cache-Control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(blob->get_header_value("ETag"), mesh->get_header_value("ETag"));
  auto cached = client_->Get(blob_url, {{"If-None-Match", blob->get_header_value("ETag")}});
  ASSERT_TRUE(cached);
  EXPECT_EQ(cached->status, 304);
  EXPECT_TRUE(cached->body.empty());
  ASSERT_EQ(WaitForJob(*client_, created["job"]["id"])["state"], "succeeded");
  auto picture = client_->Get("/v1/models/" + id + "/overview.png");
  ASSERT_TRUE(picture);
  ASSERT_EQ(picture->status, 200);
  auto same = client_->Get(picture->get_header_value("Content-Location"));
  ASSERT_TRUE(same);
  EXPECT_EQ(same->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(same->body, picture->body);
  EXPECT_EQ(same->get_header_value("ETag"), "\"" + core::Sha256Hex(picture->body) + "\"");
  auto unknown = client_->Get("/v1/blobs/" + core::Sha256Hex("never stored"));
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  EXPECT_EQ(unknown->get_header_value("Content-Type"), "application/problem+json");
}

TEST_F(ServerTest, SameBytesAndOptionsReturnTheExistingModel) {
  const json first = Upload(BoxStl());
  auto res = client_->Post("/v1/models?name=part&unit=mm", BoxStl(), "application/octet-stream");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  const json second = json::parse(res->body);
  EXPECT_EQ(second["model"]["id"], first["model"]["id"]);
  EXPECT_EQ(second["created"], false);
  const json other_unit = Upload(BoxStl(), "unit=cm");
  EXPECT_NE(other_unit["model"]["id"], first["model"]["id"]);
}

TEST_F(ServerTest, ListsPageAndDeleteRemovesEverything) {
  std::vector<std::string> ids;
  for (int i = 1; i <= 3; ++i) ids.push_back(Upload(BoxStl(10 + i, 5, 5))["model"]["id"]);
  const json page = Body(client_->Get("/v1/models?limit=2"));
  EXPECT_EQ(page["total"], 3);
  EXPECT_EQ(page["models"].size(), 2u);
  EXPECT_EQ(page["next"], "/v1/models?limit=2&offset=2");
  auto removed = client_->Delete("/v1/models/" + ids[0]);
  ASSERT_TRUE(removed);
  EXPECT_EQ(removed->status, 204);
  ExpectProblem(client_->Get("/v1/models/" + ids[0]), 404, "not found");
  ExpectProblem(client_->Get("/v1/models/" + ids[0] + "/poses/0"), 404, "not found");
  ExpectProblem(client_->Get("/v1/models/" + ids[0] + "/mesh"), 404, "not found");
  ExpectProblem(client_->Delete("/v1/models/" + ids[0]), 404, "not found");
  EXPECT_EQ(Body(client_->Get("/v1/models"))["total"], 2);
}

TEST_F(ServerTest, BadInputsGetTheirStatusAndLoseNothing) {
  const json kept = Upload(BoxStl());
  ExpectProblem(client_->Post("/v1/models", std::string(2000, '\x07'), "application/octet-stream"),
                415, "no mesh reader");
  ExpectProblem(client_->Post("/v1/models", "", "application/octet-stream"), 422, "empty");
  ExpectProblem(
      client_->Post("/v1/models", "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 blah\n",
                    "application/octet-stream"),
      422, "");
  ExpectProblem(client_->Post("/v1/models?unit=furlong", BoxStl(), "application/octet-stream"), 400,
                "'unit'");
  ExpectProblem(client_->Post("/v1/models?max_poses=lots", BoxStl(), "application/octet-stream"),
                400, "'max_poses'");
  ExpectProblem(client_->Post("/v1/models?format=docx", BoxStl(), "application/octet-stream"), 415,
                "docx");
  ExpectProblem(client_->Post("/v1/models?probability=maybe", BoxStl(), "application/octet-stream"),
                400, "'probability'");
  ExpectProblem(
      client_->Post("/v1/models?protocol=drop,friction:-2", BoxStl(), "application/octet-stream"),
      400, "'protocol'");
  ExpectProblem(client_->Get("/v1/models?limit=0"), 400, "'limit'");
  ExpectProblem(client_->Get("/v1/models/m_0123456789abcdef"), 404, "not found");
  ExpectProblem(client_->Get("/v1/jobs/j_0123456789abcdef"), 404, "not found");
  ExpectProblem(client_->Get("/v1/nowhere"), 404, "/v1/nowhere");
  const std::string model_id = kept["model"]["id"];
  ExpectProblem(client_->Get("/v1/models/" + model_id + "/poses/0/image.png?kind=xray"), 400,
                "'kind'");
  // A file that crashes Debian's assimp 5.2.5: contained in the parser's child process.
  const std::string crasher = testing::ReadFileBytes(
      testing::CorpusMesh("3mf-consortium-samples/MUSTPASS_PartsRelationships.3mf"));
  ExpectProblem(client_->Post("/v1/models?format=3mf", crasher, "application/octet-stream"), 422,
                "crashed");
  auto health = client_->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(Body(client_->Get("/v1/models"))["total"], 1);
}

TEST_F(ServerTest, RequestsThatCouldDesynchroniseAConnectionAreRefused) {
  httplib::Headers headers = {{"Content-Length", "5"}};
  // A GET with a body, then a Range request: both answered with problems.
  auto with_body = client_->Get("/v1/models", {{"Transfer-Encoding", "chunked"}});
  ASSERT_TRUE(with_body);
  EXPECT_EQ(with_body->status, 400);
  auto ranged = client_->Get("/v1/models", {{"Range", "bytes=0-10"}});
  ASSERT_TRUE(ranged);
  EXPECT_EQ(ranged->status, 416);
  auto encoded = client_->Post("/v1/models", {{"Content-Encoding", "gzip"}}, BoxStl(),
                               "application/octet-stream");
  ASSERT_TRUE(encoded);
  EXPECT_EQ(encoded->status, 415);
}

TEST_F(ServerTest, TheFirewallRefusesOversizeRequestsBeforeReadingThem) {
  auto long_path = client_->Get("/v1/models/" + std::string(5000, 'a'));
  ASSERT_TRUE(long_path);
  EXPECT_EQ(long_path->status, 414);
  httplib::Headers many;
  for (int i = 0; i < 80; ++i) many.emplace("X-Filler-" + std::to_string(i), "1");
  auto crowded = client_->Get("/v1/models", many);
  ASSERT_TRUE(crowded);
  EXPECT_EQ(crowded->status, 431);
  // Small JSON routes take 1 MiB and no chunks; the check comes from the headers alone, so
  // the answer comes before the body is sent.
  const std::string big_json =
      testing::RawExchange(server_->port(),
                           "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                           "Content-Length: 2097152\r\n\r\n{",
                           1);
  EXPECT_EQ(big_json.rfind("HTTP/1.1 413", 0), 0u) << big_json;
  EXPECT_NE(big_json.find("Connection: close"), std::string::npos) << big_json;
  // Raw, because the refusal may close the socket before a streaming client sends its last
  // chunk, and httplib's client then reports the write error instead of the answer.
  const std::string chunked =
      testing::RawExchange(server_->port(),
                           "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                           "Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n",
                           1);
  EXPECT_EQ(chunked.rfind("HTTP/1.1 411", 0), 0u) << chunked;
  // The connection still serves after every refusal.
  auto fine = client_->Get("/healthz");
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine->status, 200);
}

// Requests two HTTP parsers could frame differently (RFC 9112 6.3), the usual smuggling and
// injection probes: each gets its own refusal, no smuggled request is answered or executed.
TEST_F(ServerTest, SmugglingAndInjectionProbesAreEachRefused) {
  struct Probe {
    const char* name;
    std::string request;
    int status;
  };
  std::string ranges = "bytes=0-0";
  for (int i = 1; i < 2000; ++i) {
    const std::string n = std::to_string(i);
    ranges.append(",").append(n).append("-").append(n);  // no temporaries: see above
  }
  const Probe probes[] = {
      {"Content-Length and Transfer-Encoding",
       "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: 4\r\nTransfer-Encoding: chunked"
       "\r\n\r\n0\r\n\r\nPOST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}",
       400},
      {"two Content-Lengths",
       "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nContent-Length: 30\r\n\r\n{}",
       400},
      {"a transfer coding other than chunked",
       "POST /v1/models HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n",
       501},
      {"a signed Content-Length", "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n",
       400},
      {"a bare CR inside a header", "GET /healthz HTTP/1.1\r\nHost: x\rX-Injected: 1\r\n\r\n", 400},
      {"a gzip bomb on the match route",
       "POST /v1/match?camera=c HTTP/1.1\r\nHost: x\r\nContent-Encoding: gzip\r\n"
       "Content-Length: 20\r\n\r\n\x1f\x8b" +
           std::string(18, '\0'),
       415},
      {"2,000 ranges", "GET /v1/models HTTP/1.1\r\nHost: x\r\nRange: " + ranges + "\r\n\r\n", 400},
      {"a NUL in the path", std::string("GET /v1/models/\0x HTTP/1.1\r\nHost: x\r\n\r\n", 36), 400},
  };
  for (const Probe& probe : probes) {
    SCOPED_TRACE(probe.name);
    const std::string reply = testing::RawExchange(server_->port(), probe.request, 1);
    EXPECT_EQ(reply.rfind("HTTP/1.1 " + std::to_string(probe.status), 0), 0u) << reply;
    size_t answers = 0;
    for (size_t at = reply.find("HTTP/1.1 "); at != std::string::npos;
         at = reply.find("HTTP/1.1 ", at + 1)) {
      ++answers;
    }
    EXPECT_EQ(answers, 1u) << "a smuggled request was answered: " << reply;
  }
  // The smuggled POST /v1/keys made no key.
  auto keys = client_->Get("/v1/keys");
  ASSERT_TRUE(keys);
  EXPECT_EQ(json::parse(keys->body)["keys"].size(), 0u) << keys->body;
}

// Found by fuzz/fuzz_http_request: the 404 problem echoes the path, and nlohmann's dump()
// threw on the invalid UTF-8 in it from inside the error handler, ending the process.
TEST_F(ServerTest, InvalidUtf8InThePathGetsAProblemAndTheServerLives) {
  const std::string reply =
      testing::RawExchange(server_->port(),
                           "GET /v1/models/\xff\xfe%C0%80\x80 HTTP/1.1\r\nHost: x\r\n"
                           "Connection: close\r\n\r\n",
                           1);
  EXPECT_EQ(reply.rfind("HTTP/1.1 404", 0), 0u) << reply;
  EXPECT_NE(reply.find("application/problem+json"), std::string::npos) << reply;
  EXPECT_NE(reply.find("\xEF\xBF\xBD"), std::string::npos) << "invalid bytes become U+FFFD";
  auto alive = client_->Get("/healthz");
  ASSERT_TRUE(alive);
  EXPECT_EQ(alive->status, 200);
}

TEST(ServerLimitsTest, UploadsOverTheLimitGet413AlsoWhenChunked) {
  testing::TempDir dir;
  ServerProcess server(dir.File("db.sqlite"), {"--max-upload-mb", "1"});
  httplib::Client client("127.0.0.1", server.port());
  const std::string big(3 << 20, 'x');
  // A declared length over the limit is refused from the headers, before any of the body;
  // raw, so that the test does not race the refusal with writing 3 MiB.
  const std::string sized = testing::RawExchange(
      server.port(), "POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 3145728\r\n\r\n", 1);
  EXPECT_EQ(sized.rfind("HTTP/1.1 413", 0), 0u) << sized;
  // A client that asks first (curl does for large bodies) hears it instead of "100 Continue".
  const std::string asked =
      testing::RawExchange(server.port(),
                           "POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 3145728\r\n"
                           "Expect: 100-continue\r\n\r\n",
                           1);
  EXPECT_EQ(asked.rfind("HTTP/1.1 413", 0), 0u) << asked;
  EXPECT_NE(asked.find("application/problem+json"), std::string::npos) << asked;
  // Under the limit it may go on.
  const std::string welcome =
      testing::RawExchange(server.port(),
                           "POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 1000\r\n"
                           "Expect: 100-continue\r\n\r\n",
                           1);
  EXPECT_EQ(welcome.rfind("HTTP/1.1 100 Continue", 0), 0u) << welcome;
  // A chunked body has no length to judge: it is read to the limit, the rest drained, and
  // the 413 arrives intact.
  size_t sent = 0;
  auto chunked = client.Post(
      "/v1/models",
      [&](size_t, httplib::DataSink& sink) {
        if (sent >= big.size()) {
          sink.done();
          return true;
        }
        sink.write(big.data() + sent, 64 << 10);
        sent += 64 << 10;
        return true;
      },
      "application/octet-stream");
  ASSERT_TRUE(chunked);
  EXPECT_EQ(chunked->status, 413);
  EXPECT_EQ(chunked->get_header_value("Content-Type"), "application/problem+json");
  auto health = httplib::Client("127.0.0.1", server.port()).Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

// A body refused from its Content-Length is read and dropped before the connection closes
// (a lingering close): a client that writes it all before it reads, as cpp-httplib's and
// `posedb watch` do, gets the 413, not EPIPE or a reset. In CI the watch client met the reset
// (WatchTest.RefusedAndUnreadableFrames...). Sending the body only after the whole answer has
// come is the order in which a close without lingering always resets the connection.
TEST(ServerLimitsTest, ABodyRefusedFromItsHeadIsDrainedSoTheClientReadsThe413) {
  testing::TempDir dir;
  ServerProcess server(dir.File("db.sqlite"), {"--max-upload-mb", "1"});
  const std::string body(3 << 20, 'x');
  const int fd = testing::ConnectLoopback(server.port(), 10);
  ASSERT_GE(fd, 0);
  const std::string head =
      "POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\n\r\n";
  ASSERT_EQ(::send(fd, head.data(), head.size(), MSG_NOSIGNAL), static_cast<ssize_t>(head.size()));
  std::string answer;
  char buffer[4096];
  while (answer.find("}") == std::string::npos) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    ASSERT_GT(n, 0) << "the answer ended early: " << answer;
    answer.append(buffer, static_cast<std::size_t>(n));
  }
  EXPECT_EQ(answer.rfind("HTTP/1.1 413", 0), 0u) << answer;
  EXPECT_NE(answer.find("Connection: close"), std::string::npos) << answer;
  std::size_t sent = 0;
  while (sent < body.size()) {
    const ssize_t n = ::send(fd, body.data() + sent, body.size() - sent, MSG_NOSIGNAL);
    ASSERT_GT(n, 0) << "the server reset the connection after " << sent
                    << " bytes: " << std::strerror(errno);
    sent += static_cast<std::size_t>(n);
  }
  // The server half-closed after its answer: the end comes, not a reset.
  EXPECT_EQ(::recv(fd, buffer, sizeof buffer, 0), 0) << std::strerror(errno);
  ::close(fd);

  // cpp-httplib's client, writing the whole body before it reads, hears the 413 every time.
  httplib::Client client("127.0.0.1", server.port());
  for (int i = 0; i < 5; ++i) {
    const auto res = client.Post("/v1/models", body, "application/octet-stream");
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    EXPECT_EQ(res->status, 413);
    EXPECT_NE(res->body.find("urn:posedb:problem:body_too_large"), std::string::npos) << res->body;
  }
  auto health = client.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

// Camera frames have one limit, POSEDB_MATCH_MAX_FRAME_MB: the request firewall judges a
// declared length by it as the match route judges a chunked body. Raised here above the 64 MiB
// default (once a fixed cap of the firewall).
TEST(ServerLimitsTest, MatchFramesFollowPosedbMatchMaxFrameMb) {
  testing::TempDir dir;
  setenv("POSEDB_MATCH_MAX_FRAME_MB", "65", 1);
  ServerProcess server(dir.File("db.sqlite"));
  unsetenv("POSEDB_MATCH_MAX_FRAME_MB");
  const std::size_t limit = std::size_t{65} << 20;
  // Raw and asking first, so that only the headers are judged and no body is sent.
  const auto ask = [&server](std::size_t length) {
    return testing::RawExchange(server.port(),
                                "POST /v1/match?camera=cell-1 HTTP/1.1\r\nHost: x\r\n"
                                "Content-Length: " +
                                    std::to_string(length) + "\r\nExpect: 100-continue\r\n\r\n",
                                1);
  };
  const std::string at_limit = ask(limit);
  EXPECT_EQ(at_limit.rfind("HTTP/1.1 100 Continue", 0), 0u) << at_limit;
  const std::string over = ask(limit + 1);
  EXPECT_EQ(over.rfind("HTTP/1.1 413", 0), 0u) << over;
  EXPECT_NE(over.find("urn:posedb:problem:body_too_large"), std::string::npos) << over;
  // A frame over the old cap with its Content-Length reaches the route, which reads it whole
  // and then finds no camera named.
  httplib::Client client("127.0.0.1", server.port());
  client.set_write_timeout(60, 0);
  client.set_read_timeout(60, 0);
  const auto res =
      client.Post("/v1/match", std::string((std::size_t{64} << 20) + 1, 'x'), "image/png");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_NE(res->body.find("urn:posedb:problem:camera"), std::string::npos) << res->body;
}

// A connection to the server's port that sends half a request: it holds an HTTP thread (or a
// place in the wait list) until the 10 s read timeout.
int StalledConnection(int port) {
  const int fd = testing::ConnectLoopback(port, 10);
  EXPECT_GE(fd, 0);
  static const char kHalf[] = "GET /healthz HTTP/1.1\r\nHost: x\r\n";
  ::send(fd, kHalf, sizeof kHalf - 1, MSG_NOSIGNAL);
  return fd;
}

TEST(ServerOverloadTest, ConnectionsBeyondThreadsAndWaitListGet503AndServiceRecovers) {
  testing::TempDir dir;
  // 4 threads and the default wait list of 16: 20 stalled connections take every place.
  ServerProcess server(dir.File("db.sqlite"), {"--http-threads", "4"});
  std::vector<int> idle;
  for (int i = 0; i < 20; ++i) idle.push_back(StalledConnection(server.port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // Until the server has accepted them all, a probe may still find a place and wait; the
  // probes that do take places themselves, so a few attempts reach the refusal.
  std::string refused;
  for (int attempt = 0; attempt < 8 && refused.rfind("HTTP/1.1 503", 0) != 0; ++attempt) {
    refused = testing::RawExchange(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", 1);
  }
  EXPECT_EQ(refused.rfind("HTTP/1.1 503", 0), 0u) << refused;
  EXPECT_NE(refused.find("Retry-After: 1"), std::string::npos) << refused;
  EXPECT_NE(refused.find("urn:posedb:problem:overloaded"), std::string::npos) << refused;
  // An upload that comes then is read, dropped and refused (a client that sends its whole
  // body before reading still gets the 503); nothing of it is stored.
  const std::string upload =
      testing::RawExchange(server.port(),
                           "POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 1000\r\n\r\n" +
                               std::string(1000, 'x'),
                           1);
  EXPECT_EQ(upload.rfind("HTTP/1.1 503", 0), 0u) << upload;
  for (int fd : idle) ::close(fd);
  // The threads notice the closed connections at once; service is back.
  std::string health;
  for (int attempt = 0; attempt < 50 && health.rfind("HTTP/1.1 200", 0) != 0; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    health = testing::RawExchange(
        server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", 1);
  }
  EXPECT_EQ(health.rfind("HTTP/1.1 200", 0), 0u) << health;
  httplib::Client client("127.0.0.1", server.port());
  auto models = client.Get("/v1/models");
  ASSERT_TRUE(models);
  EXPECT_EQ(json::parse(models->body)["models"].size(), 0u);
}

// STEP uploads (issue 20): a part is computed with its exact B-rep mass and its file unit; an
// assembly, a truncated and a corrupted file get 422 with the reason and leave nothing behind.
TEST_F(ServerTest, StepUploadsAreComputedAndBadOnesGet422) {
  namespace parts = testing::cad_parts;
  const std::string step = testing::ReadFileBytes(parts::CadPart(parts::kBracketInStep));
  auto res =
      client_->Post("/v1/models?name=bracket&deflection_mm=0.02", step, "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  EXPECT_EQ(created["model"]["format"], "step");
  EXPECT_EQ(created["model"]["unit"], "in");
  EXPECT_EQ(created["model"]["options"]["deflection_mm"], 0.02);
  const json job = WaitForJob(*client_, created["job"]["id"]);
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const json model = Body(client_->Get("/v1/models/" + created["model"]["id"].get<std::string>()));
  EXPECT_EQ(model["mass"]["source"], "brep");
  const double volume = parts::BracketExact().volume_mm3;
  EXPECT_NEAR(model["mass"]["volume_mm3"].get<double>(), volume, 1e-5 * volume);
  EXPECT_LT(std::abs(model["mass"]["mesh"]["volume_error"].get<double>()), 5e-3);
  EXPECT_EQ(model["mesh"]["brep"]["tessellation"]["deflection_mm"], 0.02);
  EXPECT_EQ(model["pose_count"], 5);

  const std::string assembly = testing::ReadFileBytes(parts::CadPart(parts::kAssemblyStep));
  ExpectProblem(client_->Post("/v1/models", assembly, "application/octet-stream"), 422, "2 solids");
  ExpectProblem(client_->Post("/v1/models?solid=5", assembly, "application/octet-stream"), 400,
                "solid=5");
  ExpectProblem(client_->Post("/v1/models?solids=most", assembly, "application/octet-stream"), 400,
                "'solids'");
  ExpectProblem(
      client_->Post("/v1/models", testing::ReadFileBytes(parts::CadPart(parts::kTruncatedStep)),
                    "application/octet-stream"),
      422, "STEP");
  ExpectProblem(
      client_->Post("/v1/models", testing::ReadFileBytes(parts::CadPart(parts::kCorruptedStep)),
                    "application/octet-stream"),
      422, "STEP");
  // OCCT 7.6's IGES reader crashes on this one: contained in the parser's child process.
  ExpectProblem(
      client_->Post("/v1/models", testing::ReadFileBytes(parts::CadPart(parts::kCorruptedIges)),
                    "application/octet-stream"),
      422, "");
  // A shell without a solid: refused with what was found, unless taken as an open mesh.
  const std::string open_shell = testing::ReadFileBytes(parts::CadPart(parts::kOpenShellStep));
  ExpectProblem(client_->Post("/v1/models", open_shell, "application/octet-stream"), 422,
                "no closed solid (1 open shell (5 faces), 4 free edges");
  ExpectProblem(
      client_->Post("/v1/models?open_shell=solid", open_shell, "application/octet-stream"), 400,
      "'open_shell'");
  auto picked = client_->Post("/v1/models?solids=all", assembly, "application/octet-stream");
  ASSERT_TRUE(picked);
  EXPECT_EQ(picked->status, 202) << picked->body;
  auto hull = client_->Post("/v1/models?open_shell=hull", open_shell, "application/octet-stream");
  ASSERT_TRUE(hull);
  EXPECT_EQ(hull->status, 202) << hull->body;
  auto health = client_->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(Body(client_->Get("/v1/models"))["total"], 3);
}

TEST_F(ServerTest, CancelEndsAQueuedJob) {
  // Stop the workers from taking it: a second server with no workers on another database.
  ServerProcess idle(dir_.File("idle.sqlite"), {"--workers", "0"});
  httplib::Client client("127.0.0.1", idle.port());
  auto res = client.Post("/v1/models", BoxStl(), "application/octet-stream");
  ASSERT_TRUE(res);
  const std::string job_id = json::parse(res->body)["job"]["id"];
  auto canceled = client.Delete("/v1/jobs/" + job_id);
  ASSERT_TRUE(canceled);
  EXPECT_EQ(canceled->status, 200);
  EXPECT_EQ(json::parse(canceled->body)["state"], "canceled");
  ExpectProblem(client.Delete("/v1/jobs/" + job_id), 409, "already");
}

TEST_F(ServerTest, MetricsCountRequestsByRoute) {
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(client_->Get("/healthz"));
  // Requests are counted when their response has gone out: poll until the third is.
  const std::string line =
      "posedb_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 3";
  std::string body;
  for (int attempt = 0; attempt < 50 && body.find(line) == std::string::npos; ++attempt) {
    auto res = client_->Get("/metrics");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->get_header_value("Content-Type"), "text/plain; version=0.0.4");
    body = res->body;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_NE(body.find(line), std::string::npos) << body;
  EXPECT_NE(body.find("posedb_queue_depth"), std::string::npos);
  EXPECT_NE(body.find("posedb_http_request_duration_seconds_bucket{route=\"/healthz\""),
            std::string::npos);
}

TEST(ServerRestartTest, EverythingSurvivesARestart) {
  testing::TempDir dir;
  const std::string db = dir.File("posedb.sqlite");
  std::string model_id;
  json poses_before;
  {
    ServerProcess server(db);
    httplib::Client client("127.0.0.1", server.port());
    auto res = client.Post("/v1/models?name=keep", BoxStl(), "application/octet-stream");
    ASSERT_TRUE(res);
    const json created = json::parse(res->body);
    model_id = created["model"]["id"];
    ASSERT_EQ(WaitForJob(client, created["job"]["id"])["state"], "succeeded");
    poses_before = json::parse(client.Get("/v1/models/" + model_id + "/poses")->body);
    EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
  }
  ServerProcess server(db);
  httplib::Client client("127.0.0.1", server.port());
  const json poses_after = json::parse(client.Get("/v1/models/" + model_id + "/poses")->body);
  EXPECT_EQ(poses_after, poses_before);
  EXPECT_EQ(json::parse(client.Get("/v1/models/" + model_id)->body)["name"], "keep");
}

TEST(ServerRestartTest, SigkillDuringJobsLosesNoJob) {
  testing::TempDir dir;
  const std::string db = dir.File("posedb.sqlite");
  std::vector<std::string> jobs;
  std::string running;  // a job seen running just before the kill
  {
    ServerProcess server(db, {"--workers", "1"});
    httplib::Client client("127.0.0.1", server.port());
    for (int i = 0; i < 6; ++i) {
      // Cylinders of many segments keep the worker busy for a while.
      const std::string stl = testing::EncodeBinaryStl(testing::Cylinder(10 + i, 30, 2048));
      auto res = client.Post("/v1/models", stl, "application/octet-stream");
      ASSERT_TRUE(res);
      ASSERT_EQ(res->status, 202);
      jobs.push_back(json::parse(res->body)["job"]["id"]);
    }
    // The kill must find a job running, not only queued ones (on a loaded machine 300 ms of
    // sleep may end before the worker claimed anything): wait, at most 60 s, until one is.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (running.empty() && std::chrono::steady_clock::now() < deadline) {
      for (const std::string& job_id : jobs) {
        auto res = client.Get("/v1/jobs/" + job_id);
        if (res && res->status == 200 && json::parse(res->body)["state"] == "running") {
          running = job_id;
          break;
        }
      }
      if (running.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_FALSE(running.empty()) << "no job started running within 60 s";
    EXPECT_EQ(server.Stop(SIGKILL), 128 + SIGKILL);
  }
  // Short leases would not help here: the restarted server must wait out the old ones.
  ServerProcess server(db, {"--workers", "2"});
  httplib::Client client("127.0.0.1", server.port());
  std::set<std::string> models;
  int claimed_again = 0;
  for (const std::string& job_id : jobs) {
    const json job = WaitForJob(client, job_id);
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    models.insert(job["model_id"].get<std::string>());
    // A job that ran at the kill ran again after it: claimed a second time.
    if (job["attempts"].get<int>() >= 2) ++claimed_again;
  }
  EXPECT_EQ(models.size(), jobs.size());
  // The one worker was running a job when it was killed (the job seen running, or, had that
  // one just finished, the next it claimed), and that job was not lost.
  EXPECT_GE(claimed_again, 1) << "no job was running at the kill (" << running
                              << " was seen running just before)";
  const json all = json::parse(client.Get("/v1/jobs?limit=100")->body);
  EXPECT_EQ(all["jobs"].size(), jobs.size()) << "no job duplicated";
}

}  // namespace
}  // namespace posedb

namespace posedb {
namespace {

TEST(ServerBackupTest, BackupWhileServingIsConsistentAndComplete) {
  testing::TempDir dir;
  const std::string db = dir.File("posedb.sqlite");
  ServerProcess server(db);
  httplib::Client client("127.0.0.1", server.port());
  std::vector<std::string> before;
  for (int i = 0; i < 4; ++i) {
    auto res = client.Post("/v1/models?name=b" + std::to_string(i), BoxStl(10 + i, 8, 6),
                           "application/octet-stream");
    ASSERT_TRUE(res);
    before.push_back(json::parse(res->body)["model"]["id"]);
  }
  // Keep writing while the backup runs.
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    httplib::Client busy("127.0.0.1", server.port());
    for (int i = 0; !stop.load() && i < 40; ++i) {
      busy.Post("/v1/models?name=w" + std::to_string(i), BoxStl(20 + i, 9, 7),
                "application/octet-stream");
    }
  });
  const std::string copy = dir.File("copy.sqlite");
  const auto backup = testing::RunCommand({testing::PosedbBinary(), "backup", "--db", db, copy});
  stop.store(true);
  writer.join();
  ASSERT_EQ(backup.exit_code, 0) << backup.err;
  EXPECT_NE(backup.out.find("integrity ok"), std::string::npos);
  // The copy serves: every model acknowledged before the backup is in it.
  ServerProcess restored(copy, {"--workers", "0"});
  httplib::Client from_copy("127.0.0.1", restored.port());
  for (const std::string& id : before) {
    auto res = from_copy.Get("/v1/models/" + id);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << id;
  }
  const auto again = testing::RunCommand({testing::PosedbBinary(), "backup", "--db", db, copy});
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.err.find("exists already"), std::string::npos) << again.err;
}

}  // namespace
}  // namespace posedb
