// The two binaries: the small `posedb` launcher and the `posedb-full` it hands commands to.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"

namespace posedb {
namespace {

using testing::LineCount;
using testing::PosedbBinary;
using testing::RunCommand;

std::string FullBinary() {
  return (std::filesystem::path(PosedbBinary()).parent_path() / "posedb-full").string();
}

TEST(LauncherTest, LinksTheGeometryStackOnly) {
  // What it does not load is why it starts in 3 ms instead of 13 (bench/RESULTS.md). Bullet
  // it does: `poses` runs the landing estimate (physics/landing_estimate.h); its three
  // libraries are 2 MB of the geometry stack's kind, not OpenCV's hundreds.
  const auto launcher = RunCommand({"/usr/bin/readelf", "-d", PosedbBinary()});
  ASSERT_EQ(launcher.exit_code, 0) << launcher.err;
  EXPECT_NE(launcher.out.find("libassimp"), std::string::npos);
  EXPECT_NE(launcher.out.find("libBullet"), std::string::npos);
  for (const char* heavy : {"libopencv", "libsqlite3", "libcpp-httplib", "libssl"}) {
    EXPECT_EQ(launcher.out.find(heavy), std::string::npos) << heavy;
  }
  const auto full = RunCommand({"/usr/bin/readelf", "-d", FullBinary()});
  ASSERT_EQ(full.exit_code, 0) << full.err;
  EXPECT_NE(full.out.find("libsqlite3"), std::string::npos);
}

TEST(LauncherTest, HandsOtherCommandsToTheFullBinary) {
  const auto version = RunCommand({PosedbBinary(), "version"});
  const auto full_version = RunCommand({FullBinary(), "version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.out, full_version.out);

  // `serve --help` exists only in posedb-full.
  const auto help = RunCommand({PosedbBinary(), "serve", "--help"});
  EXPECT_EQ(help.exit_code, 0) << help.err;
  EXPECT_NE(help.out.find("usage: posedb serve"), std::string::npos) << help.out;
  const auto unknown = RunCommand({PosedbBinary(), "frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_EQ(unknown.err, "posedb: error: unknown command 'frobnicate' (see 'posedb help')\n");
}

TEST(LauncherTest, FindsItsSiblingThroughASymbolicLink) {
  testing::TempDir dir;
  const std::string link = dir.File("posedb");
  std::filesystem::create_symlink(PosedbBinary(), link);
  const auto help = RunCommand({link, "serve", "--help"});
  EXPECT_EQ(help.exit_code, 0) << help.err;
}

TEST(LauncherTest, WithoutTheFullBinaryOneLineSaysWhatIsMissing) {
  testing::TempDir dir;
  const std::string alone = dir.File("posedb");
  std::filesystem::copy_file(PosedbBinary(), alone);
  std::filesystem::permissions(alone, std::filesystem::perms::owner_all);
  const auto run = RunCommand({alone, "serve"});
  EXPECT_EQ(run.exit_code, 127);
  EXPECT_EQ(run.err,
            "posedb: cannot start " + dir.File("posedb-full") + ": No such file or directory\n");
  EXPECT_EQ(LineCount(run.err), 1);
  // What it runs itself still works.
  EXPECT_EQ(RunCommand({alone, "version"}).exit_code, 0);
}

}  // namespace
}  // namespace posedb
