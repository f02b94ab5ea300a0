// The posedb binary's `drop` subcommand, run as a user runs it.
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"

namespace posedb {
namespace {

using testing::LineCount;
using testing::PosedbBinary;
using testing::RunCommand;

class CliDropTest : public ::testing::Test {
 protected:
  void SetUp() override { posedb::testing::WriteBinaryStl(box_, posedb::testing::Box(30, 20, 10)); }
  posedb::testing::TempDir dir_;
  const std::string box_ = dir_.File("box.stl");
};

TEST_F(CliDropTest, JsonIsTheDropResult) {
  const auto run = RunCommand({PosedbBinary(), "drop", box_, "--drops", "200", "--seed", "3",
                               "--threads", "2", "--restitution", "0.25", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json doc = nlohmann::json::parse(run.out);
  for (const char* key : {"id", "model_id", "params", "drops", "poses", "unmatched", "type_i",
                          "type_ii", "tv_distance", "seconds"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  EXPECT_EQ(doc["drops"], 200);
  EXPECT_EQ(doc["params"]["seed"], 3);
  EXPECT_EQ(doc["params"]["restitution"], 0.25);
  EXPECT_EQ(doc["params"]["height_mm"], 500);
  EXPECT_EQ(doc["type_ii"], 0);
  ASSERT_EQ(doc["poses"].size(), 6u);
  int total = 0;
  for (const auto& pose : doc["poses"]) {
    total += pose["count"].get<int>();
    ASSERT_EQ(pose["ci95"].size(), 2u);
    EXPECT_LE(pose["ci95"][0].get<double>(), pose["frequency"].get<double>());
    EXPECT_GE(pose["ci95"][1].get<double>(), pose["frequency"].get<double>());
  }
  EXPECT_EQ(total, 200);
}

TEST_F(CliDropTest, SameSeedSameJsonCountsWhateverTheThreads) {
  auto counts = [this](const char* threads) {
    const auto run = RunCommand(
        {PosedbBinary(), "drop", box_, "--drops", "100", "--threads", threads, "--json"});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    std::vector<int> out;
    for (const auto& pose : nlohmann::json::parse(run.out)["poses"]) {
      out.push_back(pose["count"].get<int>());
    }
    return out;
  };
  EXPECT_EQ(counts("1"), counts("2"));
}

TEST_F(CliDropTest, CsvHasAHeaderAndOneRowPerPose) {
  const auto run = RunCommand({PosedbBinary(), "drop", box_, "--drops", "100", "--csv"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.out.rfind("kind,pose_index,normal_x,normal_y,normal_z,count,frequency,", 0), 0u);
  EXPECT_EQ(LineCount(run.out), 7);
}

TEST_F(CliDropTest, TableByDefault) {
  const auto run = RunCommand({PosedbBinary(), "drop", box_, "--drops", "100"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("Type II 0"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("probability"), std::string::npos) << run.out;
}

TEST_F(CliDropTest, ErrorsAreOneLineWithANonZeroExit) {
  const auto missing = RunCommand({PosedbBinary(), "drop", dir_.File("nothing.stl")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(LineCount(missing.err), 1) << missing.err;
  const auto bad_restitution = RunCommand({PosedbBinary(), "drop", box_, "--restitution", "2"});
  EXPECT_EQ(bad_restitution.exit_code, 2);
  EXPECT_EQ(LineCount(bad_restitution.err), 1) << bad_restitution.err;
  EXPECT_NE(bad_restitution.err.find("--restitution"), std::string::npos) << bad_restitution.err;
  const auto bad_seed = RunCommand({PosedbBinary(), "drop", box_, "--seed", "-1"});
  EXPECT_EQ(bad_seed.exit_code, 2);
  EXPECT_NE(bad_seed.err.find("--seed"), std::string::npos) << bad_seed.err;
  const auto both = RunCommand({PosedbBinary(), "drop", box_, "--json", "--csv"});
  EXPECT_EQ(both.exit_code, 2);
  const auto threads = RunCommand({PosedbBinary(), "drop", box_, "--threads", "0"});
  EXPECT_EQ(threads.exit_code, 2);
  EXPECT_EQ(LineCount(threads.err), 1) << threads.err;
}

}  // namespace
}  // namespace posedb
