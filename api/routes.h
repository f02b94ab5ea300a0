#pragma once

#include <memory>

#include "api/httplib_include.h"

#include "api/api_server.h"
#include "api/metrics.h"
#include "storage/change_events.h"
#include "storage/store.h"

namespace posedb::matching {
class MatchService;
}  // namespace posedb::matching

// The API's routes, one Install function per resource (docs/DESIGN.md section 5). Internal to api/.
namespace posedb::api {

// What handlers reach; owned by the ApiServer and alive as long as it is.
struct RouteContext {
  storage::Store& store;
  Metrics& metrics;
  const ApiOptions& options;
  const ApiHooks& hooks;
  Authenticator& auth;
  storage::ChangeEvents& changes;  // published to after a camera or model changes
};

void InstallSystemRoutes(httplib::Server& http, RouteContext& ctx);
void InstallModelRoutes(httplib::Server& http, RouteContext& ctx);
void InstallJobRoutes(httplib::Server& http, RouteContext& ctx);
void InstallDropRoutes(httplib::Server& http, RouteContext& ctx);

// Camera routes publish their changes to ctx.changes, which the match service
// (matching/match_service.h) of InstallMatchRoutes listens to; InstallMatchRoutes starts its
// sync thread.
void InstallCameraRoutes(httplib::Server& http, RouteContext& ctx);
void InstallMatchRoutes(httplib::Server& http, RouteContext& ctx,
                        std::shared_ptr<matching::MatchService> match);
void InstallKeyRoutes(httplib::Server& http, RouteContext& ctx);

}  // namespace posedb::api
