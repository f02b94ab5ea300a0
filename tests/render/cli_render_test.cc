// The posedb binary's `render` subcommand, run as a user runs it.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"

namespace posedb {
namespace {

using testing::LineCount;
using testing::PosedbBinary;
using testing::RunCommand;

cv::Mat DecodeFile(const std::string& path) {
  const std::string bytes = testing::ReadFileBytes(path);
  return cv::imdecode(std::vector<unsigned char>(bytes.begin(), bytes.end()), cv::IMREAD_UNCHANGED);
}

TEST(CliRenderTest, WritesEveryPictureTheDocumentNames) {
  testing::TempDir dir;
  const std::string mesh = dir.File("bracket.stl");
  testing::WriteBinaryStl(mesh, testing::LBracket(50, 30, 5, 20));
  const std::string out = dir.File("renders");
  const auto run = RunCommand({PosedbBinary(), "render", mesh, "--out", out, "--px-per-mm", "6"});
  ASSERT_EQ(run.exit_code, 0) << run.err;

  const nlohmann::json doc = nlohmann::json::parse(testing::ReadFileBytes(out + "/poses.json"));
  ASSERT_GE(doc["poses"].size(), 4u);
  for (const char* key : {"mesh", "hull", "mass", "poses", "timing_ms", "renderer"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  for (const auto& pose : doc["poses"]) {
    const auto& render = pose["render"];
    const int width = render["width"], height = render["height"];
    EXPECT_EQ(render["px_per_mm"].get<double>(), 6.0);
    ASSERT_EQ(render["origin_px"].size(), 2u);
    EXPECT_GT(render["origin_px"][0].get<double>(), 0);
    EXPECT_LT(render["origin_px"][0].get<double>(), width);
    const struct {
      const char* kind;
      int type;
    } kinds[] = {
        {"shaded", CV_8UC1}, {"mask", CV_8UC1}, {"height", CV_16UC1}, {"bottom", CV_16UC1}};
    for (const auto& [kind, type] : kinds) {
      const std::string file = out + "/" + pose["images"][kind].get<std::string>();
      ASSERT_TRUE(std::filesystem::exists(file)) << file;
      const cv::Mat image = DecodeFile(file);
      EXPECT_EQ(image.type(), type) << file;
      EXPECT_EQ(image.cols, width) << file;
      EXPECT_EQ(image.rows, height) << file;
    }
    // The mask is 0/255 and the height image agrees with it.
    const cv::Mat mask = DecodeFile(out + "/" + pose["images"]["mask"].get<std::string>());
    const cv::Mat heights = DecodeFile(out + "/" + pose["images"]["height"].get<std::string>());
    EXPECT_EQ(cv::countNonZero(mask), cv::countNonZero(heights));
    // The underside is never above the top, and nothing where the mask is empty.
    const cv::Mat bottom = DecodeFile(out + "/" + pose["images"]["bottom"].get<std::string>());
    EXPECT_EQ(cv::countNonZero(bottom > heights), 0);
    EXPECT_EQ(cv::countNonZero((bottom > 0) & (mask == 0)), 0);
    EXPECT_EQ(cv::countNonZero(mask == 255) + cv::countNonZero(mask == 0), mask.rows * mask.cols);
  }
  for (const char* picture : {"overview.png", "contact-sheet.png"}) {
    const cv::Mat image = DecodeFile(out + "/" + picture);
    EXPECT_EQ(image.type(), CV_8UC3) << picture;
    EXPECT_GT(image.cols, 200) << picture;
  }
  EXPECT_EQ(doc["overview"], "overview.png");
  EXPECT_EQ(doc["contact_sheet"], "contact-sheet.png");
}

TEST(CliRenderTest, SizeFixesTheImageSize) {
  testing::TempDir dir;
  const std::string mesh = dir.File("box.stl");
  testing::WriteBinaryStl(mesh, testing::Box(30, 20, 10));
  const auto run =
      RunCommand({PosedbBinary(), "render", mesh, "--out", dir.path(), "--size", "320x240"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json doc = nlohmann::json::parse(testing::ReadFileBytes(dir.File("poses.json")));
  ASSERT_EQ(doc["poses"].size(), 6u);
  for (const auto& pose : doc["poses"]) {
    EXPECT_EQ(pose["render"]["width"], 320);
    EXPECT_EQ(pose["render"]["height"], 240);
    EXPECT_DOUBLE_EQ(pose["render"]["px_per_mm"].get<double>(), (320 - 16) / 30.0);
    const cv::Mat mask = DecodeFile(dir.File(pose["images"]["mask"].get<std::string>()));
    EXPECT_EQ(mask.cols, 320);
    EXPECT_EQ(mask.rows, 240);
  }
}

TEST(CliRenderTest, ErrorsAreOneLineAndNonZero) {
  testing::TempDir dir;
  const std::string mesh = dir.File("box.stl");
  testing::WriteBinaryStl(mesh, testing::Box(30, 20, 10));
  const std::vector<std::vector<std::string>> bad = {
      {"render", mesh},                                                     // no --out
      {"render", mesh, "--out", mesh + "/inside-a-file"},                   // unwritable
      {"render", mesh, "--out", dir.File("a"), "--size", "12by5"},          // bad size
      {"render", mesh, "--out", dir.File("b"), "--size", "0x100"},          // bad size
      {"render", mesh, "--out", dir.File("c"), "--size", "100000x100000"},  // bad size
      {"render", mesh, "--out", dir.File("d"), "--size", "64x64", "--px-per-mm", "3"},
      {"render", mesh, "--out", dir.File("e"), "--px-per-mm", "-2"},
      {"render", dir.File("missing.stl"), "--out", dir.File("f")},
  };
  for (std::vector<std::string> args : bad) {
    args.insert(args.begin(), PosedbBinary());
    const auto run = RunCommand(args);
    EXPECT_NE(run.exit_code, 0) << args[3];
    EXPECT_EQ(LineCount(run.err), 1) << run.err;
    EXPECT_EQ(run.err.rfind("posedb: ", 0), 0u) << run.err;
  }
}

}  // namespace
}  // namespace posedb
