#pragma once

#include <string_view>
#include <vector>

// Numbered schema migrations (docs/STYLE.md rule 18): never edited once landed; a change is a new
// entry. Migration i takes user_version i to i + 1. Internal to storage/.
namespace posedb::storage {

const std::vector<std::string_view>& Migrations();

}  // namespace posedb::storage
