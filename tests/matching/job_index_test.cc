// The match index the poses job builds from its renders in memory and stores with the model
// (jobs/poses_job.cc) against the one the match service builds from the stored PNGs
// (matching/index_from_renders.h): the same index, current for the server. The jobs run in the
// real `posedb serve`; the database is read after it stopped.
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "matching/index_from_renders.h"
#include "storage/sqlite_store.h"
#include "tests/support/job_wait.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"
#include "vision/pose_index.h"

namespace posedb::matching {
namespace {

using nlohmann::json;

constexpr double kTol = 1e-9;

void ExpectSameTemplate(const vision::PoseTemplate& a, const vision::PoseTemplate& b) {
  EXPECT_EQ(a.pose_index, b.pose_index);
  EXPECT_TRUE(a.X_RM.matrix().isApprox(b.X_RM.matrix(), kTol));
  EXPECT_EQ(a.symmetry_class, b.symmetry_class);
  EXPECT_NEAR(a.top_height_mm, b.top_height_mm, kTol);
  EXPECT_NEAR(a.area_mm2, b.area_mm2, kTol);
  EXPECT_NEAR(a.perimeter_mm, b.perimeter_mm, kTol);
  EXPECT_NEAR((a.centroid_R - b.centroid_R).norm(), 0, kTol);
  for (int k = 0; k <= vision::kMaxMomentOrder; ++k) {
    const auto u = static_cast<size_t>(k);
    EXPECT_NEAR(std::abs(a.moments[u] - b.moments[u]), 0, kTol * (1 + std::abs(a.moments[u])))
        << "order " << k;
    EXPECT_NEAR(a.edge_power[u], b.edge_power[u], kTol * (1 + std::abs(a.edge_power[u])))
        << "order " << k;
  }
  EXPECT_EQ(a.silhouette_order, b.silhouette_order);
  EXPECT_EQ(a.symmetry_order, b.symmetry_order);
  EXPECT_EQ(a.orientation_order, b.orientation_order);
  EXPECT_NEAR(a.px_per_mm, b.px_per_mm, kTol);
  EXPECT_NEAR((a.origin_px - b.origin_px).norm(), 0, kTol);
  EXPECT_EQ(a.mask_width, b.mask_width);
  EXPECT_EQ(a.mask_height, b.mask_height);
  EXPECT_EQ(a.mask, b.mask);
  EXPECT_EQ(a.height_cmm, b.height_cmm);
  EXPECT_NEAR(a.mean_height_mm, b.mean_height_mm, kTol);
  ASSERT_EQ(a.inner_edges_R.size(), b.inner_edges_R.size());
  for (size_t i = 0; i < a.inner_edges_R.size(); ++i) {
    EXPECT_NEAR((a.inner_edges_R[i] - b.inner_edges_R[i]).norm(), 0, kTol);
  }
}

TEST(JobIndexTest, ThePosesJobStoresTheIndexTheRendersGive) {
  testing::TempDir dir;
  const std::string db = dir.File("posedb.sqlite");
  struct Part {
    const char* name;
    geometry::TriangleMesh mesh;
    std::string model_id;
  };
  std::vector<Part> parts;
  parts.push_back({"bracket", testing::LBracket(50, 30, 5, 20), ""});
  parts.push_back({"nut", testing::HexNut(17, 8, 10), ""});
  {
    testing::ServerProcess server(db);
    httplib::Client client("127.0.0.1", server.port());
    client.set_read_timeout(60, 0);
    for (Part& part : parts) {
      auto res = client.Post(std::string("/v1/models?unit=mm&name=") + part.name,
                             testing::EncodeBinaryStl(part.mesh), "application/octet-stream");
      ASSERT_TRUE(res);
      ASSERT_EQ(res->status, 202) << res->body;
      const json created = json::parse(res->body);
      ASSERT_EQ(testing::WaitForJob(client, created["job"]["id"])["state"], "succeeded");
      part.model_id = created["model"]["id"];
      // The job logs how long the build took.
      const std::string log = server.Log();
      const size_t line = log.find("match index of model " + part.model_id + " (");
      ASSERT_NE(line, std::string::npos) << log;
      std::cout << log.substr(line, log.find('\n', line) - line) << "\n";
    }
  }
  auto opened = storage::OpenSqliteStore(db);
  ASSERT_TRUE(opened.ok()) << opened.status();
  storage::Store& store = **opened;
  for (const Part& part : parts) {
    SCOPED_TRACE(part.name);
    const auto stored = store.GetMatchIndex(part.model_id);
    ASSERT_TRUE(stored.ok()) << stored.status();
    EXPECT_EQ(stored->format_version, vision::kIndexFormatVersion);
    const auto renders = store.ListRenders(part.model_id);
    ASSERT_TRUE(renders.ok());
    EXPECT_EQ(stored->source_sha256, storage::MatchIndexSourceSha256(*renders));
    const auto from_job = vision::DeserializeModelIndex(stored->features);
    ASSERT_TRUE(from_job.ok()) << from_job.status();
    const auto from_pngs = ModelIndexFromStoredRenders(store, part.model_id);
    ASSERT_TRUE(from_pngs.ok()) << from_pngs.status();

    EXPECT_EQ(from_job->model_id, part.model_id);
    EXPECT_EQ(from_job->source_sha256, from_pngs->source_sha256);
    const auto poses = store.ListPoses(part.model_id);
    ASSERT_TRUE(poses.ok());
    ASSERT_EQ(from_job->poses.size(), poses->size());
    ASSERT_EQ(from_job->poses.size(), from_pngs->poses.size());
    for (size_t i = 0; i < from_job->poses.size(); ++i) {
      SCOPED_TRACE("pose " + std::to_string(i));
      ExpectSameTemplate(from_job->poses[i], from_pngs->poses[i]);
    }
    ASSERT_EQ(from_job->pairs.size(), from_pngs->pairs.size());
    for (size_t i = 0; i < from_job->pairs.size(); ++i) {
      const vision::PosePair& a = from_job->pairs[i];
      const vision::PosePair& b = from_pngs->pairs[i];
      EXPECT_EQ(a.a, b.a);
      EXPECT_EQ(a.b, b.b);
      EXPECT_NEAR(a.difference_mm, b.difference_mm, kTol);
      EXPECT_NEAR(a.mirror_difference_mm, b.mirror_difference_mm, kTol);
      EXPECT_EQ(a.inner_distinguishable, b.inner_distinguishable);
    }
    // The very same bytes (signed zeros included: the store gives -0.0 back as 0.0).
    EXPECT_TRUE(vision::SerializeModelIndex(*from_pngs) == stored->features);
  }
}

}  // namespace
}  // namespace posedb::matching
