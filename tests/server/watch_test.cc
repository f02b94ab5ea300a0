// `posedb watch` against the real server: frames from a folder and a video file go to
// POST /v1/match and come back as one JSON line each; missing sources, unreachable servers,
// refused frames, --max-frames and SIGTERM. Frames are synthesized from the same renders the
// server computes (tests/vision/synthetic.h), as in tests/vision/match_server_test.cc.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

// Eigen (through the synthetic frames) before httplib.
#include "core/png.h"
#include "tests/support/job_wait.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"
#include "tests/support/test_pki.h"
#include "tests/vision/synthetic.h"
#include "vision/frame_io.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

namespace posedb {
namespace {

using nlohmann::json;
using testing::LineCount;
using testing::PosedbBinary;
using testing::RunCommand;
using testing::ServerProcess;

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr double kMmPerPx = 0.25;

// Where the part lies in frame k of a test: x, y in mm and theta in degrees.
struct Place {
  double x_mm;
  double y_mm;
  double theta_deg;
};
Place PlaceOf(int k) { return {-20.0 + 9.5 * k, 6.25 - 3.0 * k, 15.0 + 20.0 * k}; }

std::vector<json> JsonLines(const std::string& text) {
  std::vector<json> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  return lines;
}

cv::Mat MatOf(const vision::GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()))
      .clone();
}

// A port nobody listens on (bound once by the kernel's choice, then closed).
int UnusedPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  ::close(fd);
  return ntohs(address.sin_port);
}

class WatchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    part_ = new testing::RenderedPart(testing::RenderMesh(testing::LBracket(50, 30, 5, 20)));
  }
  static void TearDownTestSuite() {
    delete part_;
    part_ = nullptr;
  }

  // A server with the L bracket computed and camera cell-1 (0.25 mm per px, origin at the
  // frame centre).
  // With `pki`, the server speaks HTTPS with its certificate.
  void StartServer(const std::vector<std::pair<const char*, const char*>>& env = {},
                   std::vector<std::string> args = {}, const std::string& key = "",
                   const testing::TestPki* pki = nullptr) {
    if (pki != nullptr) {
      args.insert(args.end(), {"--tls-cert", pki->server_cert, "--tls-key", pki->server_key});
    }
    scheme_ = pki != nullptr ? "https" : "http";
    for (const auto& [name, value] : env) setenv(name, value, 1);
    server_ = std::make_unique<ServerProcess>(Db(), args);
    for (const auto& [name, value] : env) unsetenv(name);
    httplib::Client client(Url());
    if (pki != nullptr) client.set_ca_cert_path(pki->ca);
    client.set_read_timeout(60, 0);
    if (!key.empty()) client.set_default_headers({{"Authorization", "Bearer " + key}});
    // Quasi-static probabilities: the pose indices are then those of the test's own analysis
    // (part_), which a landing estimate would re-sort.
    auto res = client.Post("/v1/models?name=bracket&unit=mm&probability=quasi-static",
                           testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20)),
                           "application/octet-stream");
    ASSERT_TRUE(res);
    const json created = json::parse(res->body);
    ASSERT_EQ(testing::WaitForJob(client, created["job"]["id"])["state"], "succeeded");
    model_ = created["model"]["id"];
    const json camera = {
        {"id", "cell-1"}, {"mm_per_px", kMmPerPx}, {"origin_px", {kWidth / 2.0, kHeight / 2.0}}};
    auto made = client.Post("/v1/cameras", camera.dump(), "application/json");
    ASSERT_TRUE(made);
    ASSERT_EQ(made->status, 201) << made->body;
    // A match that names the model loads its index at once; matches of every model see it
    // from then on (the job's change event loads it too, but a client may read the job as
    // succeeded a moment before the event is handled).
    auto first = client.Post("/v1/match?camera=cell-1&model=" + model_, *core::EncodePng(Frame(0)),
                             "image/png");
    ASSERT_TRUE(first);
    ASSERT_EQ(first->status, 200) << first->body;
  }

  std::string Db() const { return dir_.File("posedb.sqlite"); }

  // `posedb keys add`: a key of `role` in the database, before the server starts.
  std::string MakeKey(const std::string& role) const {
    const auto run = RunCommand({PosedbBinary(), "keys", "add", "--db", Db(), "--role", role});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return run.out.substr(0, run.out.find('\n'));
  }

  std::string Url() const { return scheme_ + "://127.0.0.1:" + std::to_string(server_->port()); }

  // The pose the bracket lies in (its first L-shaped face down) and its index in the model.
  int FlatPose() const {
    for (size_t i = 0; i < part_->pose_renders.size(); ++i) {
      const auto& mask = part_->pose_renders[i].mask;
      const double px = part_->pose_renders[i].px_per_mm;
      int covered = 0;
      for (auto v : mask.pixels) covered += v != 0;
      if (std::abs(covered / (px * px) - 375) < 5) return static_cast<int>(i);
    }
    ADD_FAILURE() << "no flat pose";
    return 0;
  }
  int FlatPoseIndex() const {
    return part_->pose_renders[static_cast<size_t>(FlatPose())].pose_index;
  }

  vision::GrayImage Frame(int k, int width = kWidth, int height = kHeight) const {
    const Place place = PlaceOf(k);
    const vision::CameraModel camera = testing::ScaleCamera(kMmPerPx, width, height);
    testing::FrameStyle style;
    style.noise_sigma = 2;
    return testing::SynthesizeFrame(
        width, height, camera, *part_,
        {{FlatPose(), place.x_mm, place.y_mm, place.theta_deg * M_PI / 180, 1}}, style,
        static_cast<std::uint32_t>(7 + k));
  }

  // A video of `count` frames: MJPEG in AVI, which Debian's OpenCV writes with FFmpeg.
  std::string WriteVideo(const std::string& name, int count) const {
    const std::string path = dir_.File(name);
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                           cv::Size(kWidth, kHeight), false);
    EXPECT_TRUE(writer.isOpened());
    for (int k = 0; k < count; ++k) writer.write(MatOf(Frame(k)));
    return path;
  }

  testing::CommandResult Watch(const std::vector<std::string>& args) const {
    std::vector<std::string> argv = {PosedbBinary(), "watch"};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  }

  // Frame k's line names the bracket in its pose, where frame k put it.
  void ExpectMatched(const json& line, int k, double tolerance_mm) const {
    ASSERT_FALSE(line.contains("error")) << line;
    EXPECT_EQ(line["frame"], k);
    EXPECT_EQ(line["width"], kWidth);
    EXPECT_EQ(line["height"], kHeight);
    ASSERT_EQ(line["parts"].size(), 1u) << line;
    const json& p = line["parts"][0];
    const Place place = PlaceOf(k);
    EXPECT_EQ(p["model_id"], model_);
    EXPECT_EQ(p["pose_index"], FlatPoseIndex());
    EXPECT_NEAR(p["x_mm"].get<double>(), place.x_mm, tolerance_mm) << line;
    EXPECT_NEAR(p["y_mm"].get<double>(), place.y_mm, tolerance_mm) << line;
    EXPECT_NEAR(p["theta_deg"].get<double>(), place.theta_deg, 20 * tolerance_mm) << line;
    ASSERT_EQ(p["T_world"].size(), 4u);
    EXPECT_EQ(p["T_world"][3], json({0.0, 0.0, 0.0, 1.0}));
    EXPECT_GT(p["score"].get<double>(), 0.9);
    EXPECT_TRUE(p["ambiguous"].is_boolean());
    EXPECT_TRUE(p["ambiguous_with"].is_array());
    EXPECT_EQ(line["unmatched"], 0);
    EXPECT_GT(line["timing_ms"]["total"].get<double>(), 0);
    EXPECT_FALSE(line["timing_ms"].contains("outline")) << "the server drew an outline unasked";
    EXPECT_GT(line["latency_ms"].get<double>(), line["timing_ms"]["total"].get<double>());
  }

  static testing::RenderedPart* part_;
  testing::TempDir dir_;
  std::unique_ptr<ServerProcess> server_;
  std::string scheme_ = "http";
  std::string model_;
};

testing::RenderedPart* WatchTest::part_ = nullptr;

TEST_F(WatchTest, AFolderOfThreeFramesGivesThreeLines) {
  StartServer();
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/frame-000.png", *core::EncodePng(Frame(0)));
  cv::imwrite(folder + "/frame-001.bmp", MatOf(Frame(1)));
  cv::imwrite(folder + "/frame-002.pgm", MatOf(Frame(2)));
  testing::WriteFileBytes(folder + "/README.txt", "not a frame");

  const auto run = Watch({"--server", Url(), "--camera", "cell-1", "--source", folder, "--models",
                          model_, "--format", "png"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<json> lines = JsonLines(run.out);
  ASSERT_EQ(lines.size(), 3u) << run.out;
  for (int k = 0; k < 3; ++k) ExpectMatched(lines[static_cast<size_t>(k)], k, 0.05);
  EXPECT_EQ(lines[0]["file"], "frame-000.png");
  EXPECT_EQ(lines[2]["file"], "frame-002.pgm");
  EXPECT_NE(run.err.find("end of the source: 3 frames (3 matched, 0 failed"), std::string::npos)
      << run.err;
}

TEST_F(WatchTest, AVideoFileGivesOneLinePerFrame) {
  StartServer();
  constexpr int kFrames = 6;
  const std::string video = WriteVideo("clip.avi", kFrames);
  for (const char* format : {"gray", "jpeg"}) {
    const auto run =
        Watch({"--server", Url(), "--camera", "cell-1", "--source", video, "--format", format});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const std::vector<json> lines = JsonLines(run.out);
    ASSERT_EQ(lines.size(), static_cast<size_t>(kFrames)) << format << "\n" << run.out;
    for (int k = 0; k < kFrames; ++k) {
      const json& line = lines[static_cast<size_t>(k)];
      ExpectMatched(line, k, 0.1);
      EXPECT_NEAR(line["source_ms"].get<double>(), 40.0 * k, 1.0) << "25 frames/s";
      EXPECT_FALSE(line.contains("file"));
    }
  }
}

TEST_F(WatchTest, MissingSourceAndUnreachableServerGiveOneErrorLine) {
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/0.png", *core::EncodePng(Frame(0)));
  const std::string nowhere = "http://127.0.0.1:" + std::to_string(UnusedPort());

  const auto missing =
      Watch({"--server", nowhere, "--camera", "cell-1", "--source", dir_.File("no-such-clip.avi")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(LineCount(missing.err), 1) << missing.err;
  EXPECT_NE(missing.err.find("no-such-clip.avi: no such file, folder or device"), std::string::npos)
      << missing.err;
  EXPECT_TRUE(missing.out.empty());

  // Refused connections are retried with back-off for --retry-s, then given up.
  const auto start = std::chrono::steady_clock::now();
  const auto down =
      Watch({"--server", nowhere, "--camera", "cell-1", "--source", folder, "--retry-s", "1"});
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(down.exit_code, 1);
  EXPECT_EQ(LineCount(down.err), 1) << down.err;
  EXPECT_NE(down.err.find("cannot connect"), std::string::npos) << down.err;
  EXPECT_NE(down.err.find("retried for 1."), std::string::npos) << down.err;
  EXPECT_GE(took_s, 1.0);
  EXPECT_TRUE(down.out.empty());

  // Bad options are usage errors (2).
  const auto usage =
      Watch({"--server", nowhere, "--camera", "cell-1", "--source", folder, "--format", "tiff"});
  EXPECT_EQ(usage.exit_code, 2);
  EXPECT_EQ(usage.err, "posedb: error: --format must be png, jpeg or gray, not 'tiff'\n");
  EXPECT_EQ(Watch({"--camera", "cell-1", "--source", folder}).exit_code, 2);
}

TEST_F(WatchTest, AnswersNoFrameCanChangeStopAtTheFirst) {
  StartServer();
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/0.png", *core::EncodePng(Frame(0)));
  const auto camera = Watch({"--server", Url(), "--camera", "cell-9", "--source", folder});
  EXPECT_EQ(camera.exit_code, 1);
  EXPECT_EQ(LineCount(camera.err), 1) << camera.err;
  EXPECT_NE(camera.err.find("answered 404"), std::string::npos) << camera.err;
  const auto model = Watch({"--server", Url(), "--camera", "cell-1", "--source", folder, "--models",
                            "m_0000000000000000"});
  EXPECT_EQ(model.exit_code, 1);
  EXPECT_EQ(LineCount(model.err), 1) << model.err;
  EXPECT_NE(model.err.find("answered 404"), std::string::npos) << model.err;
  EXPECT_TRUE(model.out.empty());
}

TEST_F(WatchTest, RefusedAndUnreadableFramesGetErrorLinesAndTheClientGoesOn) {
  // A frame over the server's 1 MiB limit is refused (413); the others match.
  StartServer({{"POSEDB_MATCH_MAX_FRAME_MB", "1"}});
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/0.png", *core::EncodePng(Frame(0)));
  testing::WriteFileBytes(folder + "/1.png", "\x89PNG, damaged");
  testing::WriteFileBytes(folder + "/2.png", *core::EncodePng(vision::GrayImage(1400, 1000, 200)));
  testing::WriteFileBytes(folder + "/3.png", *core::EncodePng(Frame(3)));
  const auto run =
      Watch({"--server", Url(), "--camera", "cell-1", "--source", folder, "--format", "gray"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<json> lines = JsonLines(run.out);
  ASSERT_EQ(lines.size(), 4u) << run.out;
  ExpectMatched(lines[0], 0, 0.05);
  EXPECT_EQ(lines[1]["frame"], 1);
  EXPECT_EQ(lines[1]["error"]["reason"], "unreadable_frame") << lines[1];
  EXPECT_FALSE(lines[1]["error"].contains("status"));
  EXPECT_EQ(lines[2]["frame"], 2);
  EXPECT_EQ(lines[2]["file"], "2.png");
  EXPECT_EQ(lines[2]["error"]["status"], 413) << lines[2];
  // The request firewall refuses it from its Content-Length, before the route reads it.
  EXPECT_EQ(lines[2]["error"]["reason"], "body_too_large");
  ExpectMatched(lines[3], 3, 0.05);
  EXPECT_NE(run.err.find("4 frames (2 matched, 2 failed"), std::string::npos) << run.err;

  // Too many failures in a row end the run. No periodic frames/s line: on a loaded machine the
  // run can outlast its 5 s interval, and the one line asserted is the reason.
  const auto strict = Watch({"--server", Url(), "--camera", "cell-1", "--source", folder,
                             "--format", "gray", "--max-errors", "2", "--stats-every-s", "0"});
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_EQ(LineCount(strict.out), 3);
  EXPECT_EQ(LineCount(strict.err), 1) << strict.err;
  EXPECT_NE(strict.err.find("2 frames in a row failed"), std::string::npos) << strict.err;
}

TEST_F(WatchTest, TheApiKeyIsSentAndAMissingOneStopsAtOnce) {
  const std::string engineer = MakeKey("engineer");
  const std::string camera = MakeKey("camera");
  StartServer({}, {"--auth", "on"}, engineer);
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/0.png", *core::EncodePng(Frame(0)));
  const std::vector<std::string> args = {"--server", Url(),      "--camera",
                                         "cell-1",   "--source", folder};

  const auto none = Watch(args);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_EQ(LineCount(none.err), 1) << none.err;
  EXPECT_NE(none.err.find("answered 401"), std::string::npos) << none.err;

  std::vector<std::string> with_key = args;
  with_key.insert(with_key.end(), {"--api-key", camera});
  const auto keyed = Watch(with_key);
  ASSERT_EQ(keyed.exit_code, 0) << keyed.err;
  ASSERT_EQ(LineCount(keyed.out), 1);
  ExpectMatched(JsonLines(keyed.out)[0], 0, 0.05);

  setenv("POSEDB_API_KEY", camera.c_str(), 1);
  const auto from_env = Watch(args);
  unsetenv("POSEDB_API_KEY");
  EXPECT_EQ(from_env.exit_code, 0) << from_env.err;
  EXPECT_EQ(LineCount(from_env.out), 1);
}

// Issue 19: a camera client on the plant network talks HTTPS; it verifies the server against
// --ca-cert and refuses it without.
TEST_F(WatchTest, HttpsWithTheCaCertMatchesAndWithoutItFailsVerification) {
  const std::string pki_dir = dir_.File("pki");
  std::filesystem::create_directory(pki_dir);
  const testing::TestPki pki = testing::MakeTestPki(pki_dir);
  StartServer({}, {}, "", &pki);
  const std::string folder = dir_.File("frames");
  std::filesystem::create_directory(folder);
  testing::WriteFileBytes(folder + "/0.png", *core::EncodePng(Frame(0)));
  const std::vector<std::string> args = {"--server", Url(),  "--camera",  "cell-1",
                                         "--source", folder, "--retry-s", "0"};
  ASSERT_EQ(Url().rfind("https://", 0), 0u);

  std::vector<std::string> trusted = args;
  trusted.insert(trusted.end(), {"--ca-cert", pki.ca});
  const auto run = Watch(trusted);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  ASSERT_EQ(LineCount(run.out), 1) << run.out;
  ExpectMatched(JsonLines(run.out)[0], 0, 0.05);

  const auto untrusted = Watch(args);
  EXPECT_EQ(untrusted.exit_code, 1);
  EXPECT_EQ(LineCount(untrusted.out), 0) << untrusted.out;
  EXPECT_NE(untrusted.err.find("SSL"), std::string::npos) << untrusted.err;
}

TEST_F(WatchTest, MaxFramesStops) {
  StartServer();
  const std::string video = WriteVideo("clip.avi", 8);
  const auto run = Watch({"--server", Url(), "--camera", "cell-1", "--source", video,
                          "--max-frames", "3", "--stats-every-s", "0"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<json> lines = JsonLines(run.out);
  ASSERT_EQ(lines.size(), 3u) << run.out;
  for (int k = 0; k < 3; ++k) ExpectMatched(lines[static_cast<size_t>(k)], k, 0.1);
  EXPECT_EQ(run.err.rfind("posedb watch: --max-frames reached: 3 frames", 0), 0u) << run.err;
}

TEST_F(WatchTest, AStreamIsReadLiveAndSendsItsNewestFrames) {
  StartServer();
  // An HTTP stream: the video file served by a small server of the test's own. FFmpeg reads it
  // faster than real time, so the reading thread skips frames; at its end it is reopened.
  const std::string video = testing::ReadFileBytes(WriteVideo("clip.avi", 6));
  httplib::Server http;
  http.Get("/clip.avi", [&video](const httplib::Request&, httplib::Response& res) {
    res.set_content(video, "video/x-msvideo");
  });
  const int port = http.bind_to_any_port("127.0.0.1");
  std::thread serving([&http] { http.listen_after_bind(); });
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/clip.avi";
  const auto run = Watch({"--server", Url(), "--camera", "cell-1", "--source", url, "--max-frames",
                          "4", "--stats-every-s", "0"});
  http.stop();
  serving.join();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<json> lines = JsonLines(run.out);
  ASSERT_EQ(lines.size(), 4u) << run.out;
  const double now_ms =
      std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch())
          .count();
  for (size_t i = 0; i < lines.size(); ++i) {
    ASSERT_FALSE(lines[i].contains("error")) << lines[i];
    EXPECT_EQ(lines[i]["parts"].size(), 1u) << lines[i];
    EXPECT_NEAR(lines[i]["source_ms"].get<double>(), now_ms, 120e3) << "capture time, Unix ms";
    if (i > 0) {
      EXPECT_GT(lines[i]["frame"], lines[i - 1]["frame"]);
    }
  }
  EXPECT_NE(run.err.find("--max-frames reached: 4 frames (4 matched"), std::string::npos)
      << run.err;
}

TEST_F(WatchTest, SigtermStopsWithASummary) {
  StartServer();
  const std::string video = WriteVideo("clip.avi", 40);
  const std::string err_path = dir_.File("watch.err");
  const std::vector<std::string> argv = {PosedbBinary(), "watch",  "--server",        Url(),
                                         "--camera",     "cell-1", "--source",        video,
                                         "--fps",        "10",     "--stats-every-s", "0.3"};
  int out[2];
  ASSERT_EQ(::pipe2(out, O_CLOEXEC), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::vector<char*> args;
    for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out[1], STDOUT_FILENO);
    ::dup2(err, STDERR_FILENO);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(out[1]);
  // Read until 5 lines came (0.5 s at 10 frames/s), then ask it to stop.
  std::string text;
  bool signalled = false;
  for (;;) {
    pollfd fd{out[0], POLLIN, 0};
    if (::poll(&fd, 1, 60000) <= 0) break;
    char buffer[4096];
    const ssize_t n = ::read(out[0], buffer, sizeof buffer);
    if (n <= 0) break;
    text.append(buffer, static_cast<size_t>(n));
    if (!signalled && LineCount(text) >= 5) {
      ::kill(pid, SIGTERM);
      signalled = true;
    }
  }
  ::close(out[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(signalled);
  const std::vector<json> lines = JsonLines(text);
  EXPECT_GE(lines.size(), 5u);
  EXPECT_LT(lines.size(), 40u);
  const std::string err = testing::ReadFileBytes(err_path);
  EXPECT_NE(err.find("posedb watch: SIGTERM: " + std::to_string(lines.size()) + " frames"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("frames/s, latency p50"), std::string::npos) << err;
}

// The figures in README.md ("The camera client on the cell PC"): 1280 x 960 frames from a
// video file in each format, as fast as the server answers. Disabled (it measures, it does not
// check); run it with
//   build/tests/server/watch_tests --gtest_also_run_disabled_tests --gtest_filter='*Throughput*'
TEST_F(WatchTest, DISABLED_Throughput1280x960) {
  StartServer();
  constexpr int kW = 1280;
  constexpr int kH = 960;
  const std::string path = dir_.File("big.avi");
  {
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, cv::Size(kW, kH),
                           false);
    ASSERT_TRUE(writer.isOpened());
    std::vector<cv::Mat> frames;
    for (int k = 0; k < 10; ++k) frames.push_back(MatOf(Frame(k, kW, kH)));
    for (int k = 0; k < 100; ++k) writer.write(frames[static_cast<size_t>(k % 10)]);
  }
  for (int round = 0; round < 2; ++round) {
    for (const char* format : {"gray", "png", "jpeg"}) {
      const auto run = Watch({"--server", Url(), "--camera", "cell-1", "--source", path, "--format",
                              format, "--stats-every-s", "0"});
      ASSERT_EQ(run.exit_code, 0) << run.err;
      double encode_ms = 0;
      const std::vector<json> lines = JsonLines(run.out);
      for (const json& line : lines) encode_ms += line["encode_ms"].get<double>();
      std::printf("%-5s encode %.1f ms/frame; %s", format, encode_ms / lines.size(),
                  run.err.c_str());
      if (round == 0) std::printf("%s\n", run.out.substr(0, run.out.find('\n')).c_str());
    }
  }
}

}  // namespace
}  // namespace posedb
