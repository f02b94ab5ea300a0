#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "core/mutex.h"
#include "core/result.h"
#include "core/thread_annotations.h"
#include "storage/store.h"

// Who may do what (docs/DESIGN.md section 1 users): API keys sent as "Authorization: Bearer" (or,
// by the dashboard, as the cookie kKeyCookie), stored as SHA-256, with roles, and per-key rate
// limits. Thread-safe.
namespace posedb::api {

// The cookie the dashboard keeps its API key in (web/index.html sets it, SameSite=Strict).
inline constexpr std::string_view kKeyCookie = "posedb_key";

enum class Role { kCamera = 0, kEngineer = 1, kAdmin = 2 };
std::string_view RoleName(Role role);
core::Result<Role> ParseRole(std::string_view name);

// The caller of a request. Without authentication every caller is the local admin.
struct Principal {
  std::string key_id;  // "" without authentication
  std::string name;
  Role role = Role::kAdmin;
};

struct AuthOptions {
  bool enabled = false;
  // Sustained requests per second and burst, per key and role.
  double camera_rate = 500, engineer_rate = 50, admin_rate = 50;
  double burst_seconds = 2;  // a bucket holds this many seconds' worth
};

// A new random key, "pdb_" and 40 hex digits (160 bits from the kernel's CSPRNG, core/random.h).
std::string GenerateApiKey();

// The value of the cookie `name` in a Cookie header value ("a=1; b=2", RFC 6265 section 5.4;
// also tolerates missing spaces, tabs and a value in double quotes); the first one when the
// name comes twice. nullopt when it is not there. Thread-safe.
std::optional<std::string> CookieValue(std::string_view cookie_header, std::string_view name);

class Authenticator {
 public:
  Authenticator(storage::Store& store, AuthOptions options);

  bool enabled() const { return options_.enabled; }

  // The principal of an "Authorization" header value. kUnauthenticated "unauthenticated" for
  // a missing, malformed, unknown or revoked key (answered 401); store errors as they come.
  core::Result<Principal> Authenticate(const std::string& authorization) EXCLUDES(mu_);

  // The principal of a bare key (the value of the kKeyCookie cookie); errors as Authenticate.
  core::Result<Principal> AuthenticateKey(std::string_view key) EXCLUDES(mu_);

  // Spends one token of the principal's bucket. kRateLimited "rate_limited" with the
  // seconds to wait in *retry_after_s when it is empty.
  core::Status Admit(const Principal& principal, int* retry_after_s) EXCLUDES(mu_);

 private:
  struct Bucket {
    double tokens = 0;
    std::chrono::steady_clock::time_point refilled;
  };
  double RateOf(Role role) const;

  storage::Store& store_;
  const AuthOptions options_;
  core::Mutex mu_;
  std::map<std::string, Principal> known_ GUARDED_BY(mu_);  // key sha256 -> principal
  std::map<std::string, Bucket> buckets_ GUARDED_BY(mu_);   // key id -> bucket
  std::chrono::steady_clock::time_point known_loaded_ GUARDED_BY(mu_);
};

// Makes an API key in the store (for the keys route and `posedb keys add`); returns the record
// and the key, which is shown this once and stored only as its SHA-256.
core::Result<std::pair<storage::ApiKeyRecord, std::string>> MakeApiKey(storage::Store& store,
                                                                       Role role, std::string name);

}  // namespace posedb::api
