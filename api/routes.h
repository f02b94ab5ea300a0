#pragma once

#include "api/httplib_include.h"

#include "api/api_server.h"
#include "api/metrics.h"
#include "storage/store.h"

// The API's routes, one Install function per resource (DESIGN.md section 5). Internal to api/.
namespace posedb::api {

// What handlers reach; owned by the ApiServer and alive as long as it is.
struct RouteContext {
  storage::Store& store;
  Metrics& metrics;
  const ApiOptions& options;
  const ApiHooks& hooks;
};

void InstallSystemRoutes(httplib::Server& http, RouteContext& ctx);
void InstallModelRoutes(httplib::Server& http, RouteContext& ctx);
void InstallJobRoutes(httplib::Server& http, RouteContext& ctx);
void InstallDropRoutes(httplib::Server& http, RouteContext& ctx);

}  // namespace posedb::api
