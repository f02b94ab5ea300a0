// API keys, roles and rate limits on the real server.
#include <chrono>
#include <string>
#include <thread>

#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "api/httplib_include.h"

namespace posedb {
namespace {

using nlohmann::json;

std::string MakeKey(const std::string& db, const std::string& role) {
  const auto run =
      testing::RunCommand({testing::PosedbBinary(), "keys", "add", "--db", db, "--role", role,
                           "--name", role + " for tests"});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  std::string key = run.out;
  while (!key.empty() && key.back() == '\n') key.pop_back();
  return key;
}

httplib::Headers Bearer(const std::string& key) { return {{"Authorization", "Bearer " + key}}; }

class AuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = dir_.File("posedb.sqlite");
    admin_ = MakeKey(db_, "admin");
    engineer_ = MakeKey(db_, "engineer");
    other_engineer_ = MakeKey(db_, "engineer");
    camera_ = MakeKey(db_, "camera");
    server_ = std::make_unique<testing::ServerProcess>(
        db_, std::vector<std::string>{"--auth", "on", "--rate-engineer", "20"});
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
  }

  testing::TempDir dir_;
  std::string db_, admin_, engineer_, other_engineer_, camera_;
  std::unique_ptr<testing::ServerProcess> server_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(AuthTest, KeysAreStoredHashed) {
  EXPECT_EQ(admin_.rfind("pdb_", 0), 0u);
  EXPECT_EQ(admin_.size(), 44u);
  const std::string bytes = testing::ReadFileBytes(db_);
  EXPECT_EQ(bytes.find(admin_), std::string::npos) << "the key itself must not be stored";
}

TEST_F(AuthTest, NoKeyOrABadKeyIs401AndPublicPathsStayOpen) {
  auto none = client_->Get("/v1/models");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(none->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer realm=\"posedb\"");
  auto bad = client_->Get("/v1/models", Bearer("pdb_0000000000000000000000000000000000000000"));
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 401);
  auto malformed = client_->Get("/v1/models", {{"Authorization", "Basic abc"}});
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 401);
  for (const char* open : {"/healthz", "/openapi.yaml", "/"}) {
    auto res = client_->Get(open);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << open;
  }
  // An upload refused for want of a key leaves nothing behind on the connection.
  auto upload = client_->Post("/v1/models", testing::EncodeBinaryStl(testing::Box(3, 4, 5)),
                              "application/octet-stream");
  ASSERT_TRUE(upload);
  EXPECT_EQ(upload->status, 401);
}

TEST_F(AuthTest, RolesDecideWhatAKeyMayDo) {
  const std::string stl = testing::EncodeBinaryStl(testing::Box(30, 20, 10));
  auto as_camera = client_->Post("/v1/models", Bearer(camera_), stl, "application/octet-stream");
  ASSERT_TRUE(as_camera);
  EXPECT_EQ(as_camera->status, 403) << as_camera->body;
  auto as_engineer = client_->Post("/v1/models", Bearer(engineer_), stl, "application/octet-stream");
  ASSERT_TRUE(as_engineer);
  ASSERT_EQ(as_engineer->status, 202) << as_engineer->body;
  const std::string id = json::parse(as_engineer->body)["model"]["id"];
  auto read = client_->Get("/v1/models/" + id, Bearer(camera_));
  ASSERT_TRUE(read);
  EXPECT_EQ(read->status, 200);
  // Engineers delete their own models only; admins any.
  auto not_theirs = client_->Delete("/v1/models/" + id, Bearer(other_engineer_));
  ASSERT_TRUE(not_theirs);
  EXPECT_EQ(not_theirs->status, 403);
  auto keys_by_engineer = client_->Get("/v1/keys", Bearer(engineer_));
  ASSERT_TRUE(keys_by_engineer);
  EXPECT_EQ(keys_by_engineer->status, 403);
  auto by_admin = client_->Delete("/v1/models/" + id, Bearer(admin_));
  ASSERT_TRUE(by_admin);
  EXPECT_EQ(by_admin->status, 204);
}

TEST_F(AuthTest, AdminsMakeAndRevokeKeys) {
  auto made = client_->Post("/v1/keys", Bearer(admin_), R"({"role":"camera","name":"cell 3"})",
                            "application/json");
  ASSERT_TRUE(made);
  ASSERT_EQ(made->status, 201) << made->body;
  const json key = json::parse(made->body);
  EXPECT_EQ(key["role"], "camera");
  auto works = client_->Get("/v1/models", Bearer(key["key"]));
  ASSERT_TRUE(works);
  EXPECT_EQ(works->status, 200);
  auto list = client_->Get("/v1/keys", Bearer(admin_));
  ASSERT_TRUE(list);
  EXPECT_EQ(json::parse(list->body)["keys"].size(), 5u);
  EXPECT_EQ(list->body.find(key["key"].get<std::string>()), std::string::npos);
  auto revoked = client_->Delete("/v1/keys/" + key["id"].get<std::string>(), Bearer(admin_));
  ASSERT_TRUE(revoked);
  EXPECT_EQ(revoked->status, 204);
  // Revocation reaches the key cache within seconds.
  int status = 200;
  for (int i = 0; i < 80 && status == 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = client_->Get("/v1/models", Bearer(key["key"]))->status;
  }
  EXPECT_EQ(status, 401);
}

TEST_F(AuthTest, AKeyOverItsRateGets429WithRetryAfter) {
  int limited = 0;
  std::string retry_after;
  for (int i = 0; i < 200 && limited == 0; ++i) {
    auto res = client_->Get("/v1/jobs", Bearer(engineer_));
    ASSERT_TRUE(res);
    if (res->status == 429) {
      ++limited;
      retry_after = res->get_header_value("Retry-After");
      EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
    }
  }
  EXPECT_EQ(limited, 1) << "20 requests/s with a burst of 40 must run out within 200 requests";
  EXPECT_GE(std::stoi(retry_after), 1);
  // Other keys have buckets of their own.
  auto other = client_->Get("/v1/jobs", Bearer(other_engineer_));
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 200);
}

}  // namespace
}  // namespace posedb
