#include "api/auth.h"

#include <algorithm>
#include <cmath>

#include "core/random.h"
#include "core/sha256.h"

namespace posedb::api {
namespace {

// Revocations reach a running server within this long.
constexpr auto kKeyCacheLifetime = std::chrono::seconds(5);

// Optional whitespace around cookie names and values (RFC 6265 section 5.2).
std::string_view TrimSpace(std::string_view text) {
  constexpr std::string_view kSpace = " \t";
  const auto first = text.find_first_not_of(kSpace);
  if (first == std::string_view::npos) return {};
  return text.substr(first, text.find_last_not_of(kSpace) - first + 1);
}

core::Status Unauthenticated(std::string detail) {
  return core::UnauthenticatedError("unauthenticated", std::move(detail));
}

}  // namespace

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kCamera:
      return "camera";
    case Role::kEngineer:
      return "engineer";
    case Role::kAdmin:
      return "admin";
  }
  return "camera";
}

core::Result<Role> ParseRole(std::string_view name) {
  if (name == "camera") return Role::kCamera;
  if (name == "engineer") return Role::kEngineer;
  if (name == "admin") return Role::kAdmin;
  return core::InvalidArgumentError(
      "role", "role must be admin, engineer or camera, not '" + std::string(name) + "'");
}

std::string GenerateApiKey() { return "pdb_" + core::RandomHex(20); }

std::optional<std::string> CookieValue(std::string_view cookie_header, std::string_view name) {
  while (!cookie_header.empty()) {
    const auto end = cookie_header.find(';');
    const std::string_view pair = TrimSpace(cookie_header.substr(0, end));
    cookie_header = end == std::string_view::npos ? "" : cookie_header.substr(end + 1);
    const auto eq = pair.find('=');
    if (eq == std::string_view::npos || TrimSpace(pair.substr(0, eq)) != name) continue;
    std::string_view value = TrimSpace(pair.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
      value = value.substr(1, value.size() - 2);
    }
    return std::string(value);
  }
  return std::nullopt;
}

Authenticator::Authenticator(storage::Store& store, AuthOptions options)
    : store_(store), options_(options) {}

core::Result<Principal> Authenticator::Authenticate(const std::string& authorization) {
  if (!options_.enabled) return Principal{};
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return Unauthenticated("this server needs an API key: send \"Authorization: Bearer <key>\"");
  }
  if (authorization.size() <= kBearer.size() ||
      authorization.compare(0, kBearer.size(), kBearer) != 0) {
    return Unauthenticated("the Authorization header must be \"Bearer <key>\"");
  }
  return AuthenticateKey(std::string_view(authorization).substr(kBearer.size()));
}

core::Result<Principal> Authenticator::AuthenticateKey(std::string_view key) {
  if (!options_.enabled) return Principal{};
  if (key.empty()) {
    return Unauthenticated("this server needs an API key, and the one sent is empty");
  }
  const std::string sha = core::Sha256Hex(key);
  const auto now = std::chrono::steady_clock::now();
  {
    core::MutexLock lock(mu_);
    if (now - known_loaded_ > kKeyCacheLifetime) {
      known_.clear();
      known_loaded_ = now;
    }
    auto it = known_.find(sha);
    if (it != known_.end()) return it->second;
  }
  // No lock across the database read (docs/STYLE.md rule 16).
  const auto record = store_.FindApiKey(sha);
  if (!record.ok()) {
    if (record.status().code() == core::StatusCode::kNotFound) {
      return Unauthenticated("the API key is not known");
    }
    return record.status();
  }
  if (record->revoked_ms != 0) return Unauthenticated("the API key was revoked");
  POSEDB_ASSIGN_OR_RETURN(const Role role, ParseRole(record->role));
  Principal principal{record->id, record->name, role};
  core::MutexLock lock(mu_);
  known_[sha] = principal;
  return principal;
}

double Authenticator::RateOf(Role role) const {
  switch (role) {
    case Role::kCamera:
      return options_.camera_rate;
    case Role::kEngineer:
      return options_.engineer_rate;
    case Role::kAdmin:
      return options_.admin_rate;
  }
  return options_.engineer_rate;
}

core::Status Authenticator::Admit(const Principal& principal, int* retry_after_s) {
  if (!options_.enabled) return core::OkStatus();
  const double rate = RateOf(principal.role);
  const double capacity = std::max(1.0, rate * options_.burst_seconds);
  const auto now = std::chrono::steady_clock::now();
  core::MutexLock lock(mu_);
  auto [it, fresh] = buckets_.try_emplace(principal.key_id);
  Bucket& bucket = it->second;
  if (fresh) {
    bucket.tokens = capacity;
  } else {
    const double elapsed = std::chrono::duration<double>(now - bucket.refilled).count();
    bucket.tokens = std::min(capacity, bucket.tokens + elapsed * rate);
  }
  bucket.refilled = now;
  if (bucket.tokens >= 1) {
    bucket.tokens -= 1;
    return core::OkStatus();
  }
  *retry_after_s = std::max(1, static_cast<int>(std::ceil((1 - bucket.tokens) / rate)));
  return core::RateLimitedError(
      "rate_limited", "key " + principal.key_id + " is over its limit of " +
                          std::to_string(static_cast<int>(rate)) + " requests per second");
}

}  // namespace posedb::api
