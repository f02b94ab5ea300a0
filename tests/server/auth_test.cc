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
  const auto run = testing::RunCommand({testing::PosedbBinary(), "keys", "add", "--db", db,
                                        "--role", role, "--name", role + " for tests"});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  std::string key = run.out;
  while (!key.empty() && key.back() == '\n') key.pop_back();
  return key;
}

httplib::Headers Bearer(const std::string& key) { return {{"Authorization", "Bearer " + key}}; }

// The dashboard's way: the key in the posedb_key cookie, among others.
httplib::Headers KeyCookie(const std::string& key) {
  return {{"Cookie", "theme=dark; posedb_key=" + key + "; lang=en"}};
}

httplib::Headers With(httplib::Headers headers, const std::string& name, const std::string& value) {
  headers.emplace(name, value);
  return headers;
}

std::string ProblemType(const httplib::Result& res) {
  const json body = json::parse(res->body, nullptr, /*allow_exceptions=*/false);
  return body.is_object() ? body.value("type", "") : "";
}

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
  auto as_engineer =
      client_->Post("/v1/models", Bearer(engineer_), stl, "application/octet-stream");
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

TEST_F(AuthTest, TheKeyCookieAuthenticatesWhenThereIsNoAuthorizationHeader) {
  auto good = client_->Get("/v1/models", KeyCookie(engineer_));
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, 200) << good->body;
  auto wrong =
      client_->Get("/v1/models", KeyCookie("pdb_0000000000000000000000000000000000000000"));
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
  EXPECT_EQ(wrong->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(ProblemType(wrong), "urn:posedb:problem:unauthenticated");
  // Cookie headers as browsers and proxies write them; only the exact name counts.
  const struct {
    std::string cookie;
    int status;
  } kCases[] = {
      {"posedb_key=" + camera_, 200},
      {"a=1;posedb_key=" + camera_, 200},
      {"a=1;\tposedb_key = " + camera_ + " ;b=2", 200},
      {"a=1; posedb_key=\"" + camera_ + "\"", 200},
      {"posedb_key=" + camera_ + "; posedb_key=pdb_stale", 200},
      {"xposedb_key=" + camera_, 401},
      {"posedb_keys=" + camera_, 401},
      {"posedb_key=", 401},
      {"a=" + camera_, 401},
  };
  for (const auto& c : kCases) {
    auto res = client_->Get("/v1/models", {{"Cookie", c.cookie}});
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, c.status) << "Cookie: " << c.cookie;
  }
}

TEST_F(AuthTest, ACookieAuthenticatedChangeFromAnotherOriginIs403CrossSite) {
  const std::string origin = "http://127.0.0.1:" + std::to_string(server_->port());
  auto upload = [&](const httplib::Headers& headers, double size_mm) {
    return client_->Post("/v1/models", headers,
                         testing::EncodeBinaryStl(testing::Box(size_mm, 20, 10)),
                         "application/octet-stream");
  };
  auto foreign = upload(With(KeyCookie(engineer_), "Origin", "http://evil.example"), 30);
  ASSERT_TRUE(foreign);
  EXPECT_EQ(foreign->status, 403) << foreign->body;
  EXPECT_EQ(ProblemType(foreign), "urn:posedb:problem:cross_site");
  auto opaque = upload(With(KeyCookie(engineer_), "Origin", "null"), 30);
  ASSERT_TRUE(opaque);
  EXPECT_EQ(ProblemType(opaque), "urn:posedb:problem:cross_site");
  auto list = client_->Get("/v1/models", Bearer(admin_));
  ASSERT_TRUE(list);
  EXPECT_EQ(json::parse(list->body)["models"].size(), 0u) << "a refused upload stores nothing";

  // The dashboard's own origin, or no Origin at all, passes.
  auto same = upload(With(KeyCookie(engineer_), "Origin", origin), 31);
  ASSERT_TRUE(same);
  EXPECT_EQ(same->status, 202) << same->body;
  auto none = upload(KeyCookie(engineer_), 32);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 202) << none->body;
  // A bearer key is not asked where the request came from.
  auto bearer = upload(With(Bearer(engineer_), "Origin", "http://evil.example"), 33);
  ASSERT_TRUE(bearer);
  EXPECT_EQ(bearer->status, 202) << bearer->body;

  // Deletes likewise; reads by cookie from anywhere are not refused (SameSite keeps the
  // cookie away from other sites' pages, and they cannot read the answer).
  const std::string id = json::parse(same->body)["model"]["id"];
  auto delete_foreign = client_->Delete(
      "/v1/models/" + id, With(KeyCookie(engineer_), "Origin", "http://evil.example"));
  ASSERT_TRUE(delete_foreign);
  EXPECT_EQ(delete_foreign->status, 403);
  EXPECT_EQ(ProblemType(delete_foreign), "urn:posedb:problem:cross_site");
  auto read_foreign =
      client_->Get("/v1/models/" + id, With(KeyCookie(engineer_), "Origin", "http://evil.example"));
  ASSERT_TRUE(read_foreign);
  EXPECT_EQ(read_foreign->status, 200);
  auto delete_same =
      client_->Delete("/v1/models/" + id, With(KeyCookie(engineer_), "Origin", origin));
  ASSERT_TRUE(delete_same);
  EXPECT_EQ(delete_same->status, 204) << delete_same->body;
}

TEST_F(AuthTest, TheAuthorizationHeaderWinsOverTheCookie) {
  // A bad header is not rescued by a good cookie.
  auto bad_header =
      client_->Get("/v1/models", With(KeyCookie(admin_), "Authorization",
                                      "Bearer pdb_0000000000000000000000000000000000000000"));
  ASSERT_TRUE(bad_header);
  EXPECT_EQ(bad_header->status, 401);
  // The header's role decides, not the cookie's.
  auto camera_header =
      client_->Get("/v1/keys", With(KeyCookie(admin_), "Authorization", "Bearer " + camera_));
  ASSERT_TRUE(camera_header);
  EXPECT_EQ(camera_header->status, 403) << camera_header->body;
  EXPECT_EQ(ProblemType(camera_header), "urn:posedb:problem:forbidden");
  auto admin_header =
      client_->Get("/v1/keys", With(KeyCookie(camera_), "Authorization", "Bearer " + admin_));
  ASSERT_TRUE(admin_header);
  EXPECT_EQ(admin_header->status, 200) << admin_header->body;
  auto stale_cookie = client_->Get(
      "/v1/models", With(KeyCookie("pdb_stale"), "Authorization", "Bearer " + camera_));
  ASSERT_TRUE(stale_cookie);
  EXPECT_EQ(stale_cookie->status, 200);
}

}  // namespace
}  // namespace posedb
