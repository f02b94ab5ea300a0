#include "server/cli_keys.h"

#include <cstdio>

#include "api/auth.h"
#include "jobs/job_context.h"
#include "server/cli_common.h"
#include "storage/open_store.h"

namespace posedb::server {
namespace {

constexpr char kHelp[] =
    "usage: posedb keys add --role admin|engineer|camera [--name NAME] [--db FILE]\n"
    "       posedb keys list [--db FILE]\n"
    "       posedb keys revoke ID [--db FILE]\n"
    "\n"
    "API keys are sent as \"Authorization: Bearer <key>\" (the dashboard keeps its key in\n"
    "the posedb_key cookie). Cameras may match and read, engineers upload, run drops and\n"
    "delete their models, admins manage keys. The key is printed once; the database keeps\n"
    "only its SHA-256.\n";

}  // namespace

int RunKeysCommand(const std::vector<std::string>& raw_args) {
  const std::vector<OptionSpec> specs = {
      {"db", true, kDatabaseHelp},
      {"role", true, "admin, engineer or camera (add)"},
      {"name", true, "who or what the key is for (add)"},
      {"help", false, "show this help"},
  };
  const auto args = ParsedArgs::Parse(raw_args, specs);
  if (!args.ok()) return UsageError(args.status().message());
  if (args->Has("help") || args->positional().empty()) {
    std::printf("%s\noptions:\n%s", kHelp, OptionsHelp(specs).c_str());
    return args->Has("help") ? 0 : kExitUsage;
  }
  const std::string action = args->positional()[0];
  const std::string db = DatabaseFrom(*args);
  auto store = storage::OpenStore(db);
  if (!store.ok()) return Failure(store.status().WithContext(storage::DisplayName(db)));
  if (action == "add") {
    if (!args->Has("role")) return UsageError("keys add needs --role admin|engineer|camera");
    const auto role = api::ParseRole(*args->Get("role"));
    if (!role.ok()) return UsageError(role.status().message());
    const auto made = api::MakeApiKey(**store, *role, args->Get("name").value_or(""));
    if (!made.ok()) return Failure(made.status());
    std::printf("%s\n", made->second.c_str());
    std::fprintf(stderr, "key %s (%s) made; it is shown only now\n", made->first.id.c_str(),
                 made->first.role.c_str());
    return 0;
  }
  if (action == "list") {
    const auto keys = (*store)->ListApiKeys();
    if (!keys.ok()) return Failure(keys.status());
    std::printf("%-20s %-9s %-12s %-8s %s\n", "id", "role", "prefix", "state", "name");
    for (const auto& key : *keys) {
      std::printf("%-20s %-9s %-12s %-8s %s\n", key.id.c_str(), key.role.c_str(),
                  key.prefix.c_str(), key.revoked_ms ? "revoked" : "valid", key.name.c_str());
    }
    return 0;
  }
  if (action == "revoke") {
    if (args->positional().size() != 2) return UsageError("keys revoke needs the key's ID");
    const core::Status revoked = (*store)->RevokeApiKey(args->positional()[1], jobs::WallClockMs());
    if (!revoked.ok()) return Failure(revoked);
    std::printf("revoked %s\n", args->positional()[1].c_str());
    return 0;
  }
  return UsageError("keys: unknown action '" + action + "' (add, list or revoke)");
}

}  // namespace posedb::server
