// api/drop_json.h: the drop result's JSON and CSV (here beside the physics it encodes).
#include "api/drop_json.h"

#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/status.h"

namespace posedb::api {
namespace {

physics::DropResult SampleResult() {
  physics::DropResult r;
  r.params.drops = 10;
  r.params.seed = 18446744073709551615ULL;  // the largest seed survives the round trip
  r.drops = 10;
  r.at_rest = 9;
  r.not_at_rest = 1;
  physics::PoseCount a;
  a.pose_index = 0;
  a.normal_M = Eigen::Vector3d(0, 0, -1);
  a.count = 6;
  a.frequency = 6.0 / 9;
  a.ci95_lo = 0.35;
  a.ci95_hi = 0.88;
  a.probability = 0.5;
  physics::PoseCount b = a;
  b.pose_index = 1;
  b.normal_M = Eigen::Vector3d(0, 0, 1);
  b.count = 0;
  b.frequency = 0;
  b.probability = 0.5;
  r.poses = {a, b};
  physics::UnmatchedCluster u;
  u.normal_M = Eigen::Vector3d(1, 0, 0);
  u.count = 3;
  u.frequency = 3.0 / 9;
  r.unmatched = {u};
  r.type_i = 1;
  r.type_ii = 1;
  r.poses_seen = 2;
  r.tv_distance = 0.5;
  r.seconds = 0.25;
  return r;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(DropJsonTest, ResultHasTheDesignShape) {
  const nlohmann::json doc = DropResultJson(SampleResult(), "d1", "m7");
  for (const char* key : {"id", "model_id", "params", "drops", "poses", "unmatched", "type_i",
                          "type_ii", "tv_distance", "seconds", "not_at_rest"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  EXPECT_EQ(doc["id"], "d1");
  EXPECT_EQ(doc["model_id"], "m7");
  EXPECT_EQ(doc["drops"], 10);
  EXPECT_EQ(doc["type_i"], 1);
  EXPECT_EQ(doc["type_ii"], 1);
  EXPECT_EQ(doc["poses_computed"], 2);
  ASSERT_EQ(doc["poses"].size(), 2u);
  const nlohmann::json& pose = doc["poses"][0];
  for (const char* key : {"pose_index", "count", "frequency", "ci95", "probability", "normal"}) {
    EXPECT_TRUE(pose.contains(key)) << key;
  }
  EXPECT_EQ(pose["ci95"], nlohmann::json::array({0.35, 0.88}));
  EXPECT_EQ(pose["normal"], nlohmann::json::array({0, 0, -1}));
  ASSERT_EQ(doc["unmatched"].size(), 1u);
  EXPECT_EQ(doc["unmatched"][0]["count"], 3);
  EXPECT_EQ(doc["unmatched"][0]["normal"], nlohmann::json::array({1, 0, 0}));
  EXPECT_EQ(doc["params"]["seed"].get<std::uint64_t>(), 18446744073709551615ULL);
  // Without ids, null.
  const nlohmann::json anonymous = DropResultJson(SampleResult());
  EXPECT_TRUE(anonymous["id"].is_null());
  EXPECT_TRUE(anonymous["model_id"].is_null());
}

TEST(DropJsonTest, ParamsRoundTripAndValidate) {
  physics::DropParams params;
  params.drops = 123;
  params.height_mm = 250;
  params.restitution = 0.25;
  params.friction = 0.3;
  params.seed = 99;
  const auto back = DropParamsFromJson(DropParamsJson(params));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->drops, 123);
  EXPECT_EQ(back->height_mm, 250);
  EXPECT_EQ(back->restitution, 0.25);
  EXPECT_EQ(back->friction, 0.3);
  EXPECT_EQ(back->seed, 99u);

  const auto defaults = DropParamsFromJson(nlohmann::json::object());
  ASSERT_TRUE(defaults.ok());
  EXPECT_EQ(defaults->drops, 5000);
  EXPECT_EQ(defaults->height_mm, 500);

  auto reason = [](const char* text) {
    const auto parsed = DropParamsFromJson(nlohmann::json::parse(text));
    EXPECT_EQ(parsed.status().code(), core::StatusCode::kInvalidArgument) << text;
    return parsed.status().reason();
  };
  EXPECT_EQ(reason(R"({"restitution": 2})"), "restitution");
  EXPECT_EQ(reason(R"({"restitution": "high"})"), "restitution");
  EXPECT_EQ(reason(R"({"drops": 2.5})"), "drops");
  EXPECT_EQ(reason(R"({"drops": 0})"), "drops");
  EXPECT_EQ(reason(R"({"seed": -1})"), "seed");
  EXPECT_EQ(reason(R"({"drop": 10})"), "unknown_field");
  EXPECT_EQ(reason(R"([1, 2])"), "body");
}

TEST(DropCsvTest, OneRowPerPoseAndPerUnmatchedCluster) {
  const std::string csv = DropResultCsv(SampleResult());
  EXPECT_NE(csv.find("\r\n"), std::string::npos);
  const std::vector<std::string> lines = Lines(csv);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0],
            "kind,pose_index,normal_x,normal_y,normal_z,count,frequency,ci95_lo,ci95_hi,"
            "probability\r");
  EXPECT_EQ(lines[1], "pose,0,0,0,-1,6,0.666667,0.35,0.88,0.5\r");
  EXPECT_EQ(lines[2], "pose,1,0,0,1,0,0,0.35,0.88,0.5\r");
  EXPECT_EQ(lines[3], "unmatched,,1,0,0,3,0.333333,0,0,0\r");
}

}  // namespace
}  // namespace posedb::api
