posedb_embed(embedded_sources OpenApiYaml ${PROJECT_SOURCE_DIR}/openapi.yaml)
posedb_embed(embedded_sources DashboardHtml ${PROJECT_SOURCE_DIR}/web/index.html)

posedb_library(NAME api
  SRCS
    pose_json.cc
    drop_json.cc
    model_options.cc
    problem.cc
    metrics.cc
    resource_json.cc
    api_server.cc
    http_util.cc
    routes_system.cc
    routes_models.cc
    routes_jobs.cc
    routes_drops.cc
    ${embedded_sources}
  DEPS posedb::jobs posedb::storage posedb::physics posedb::geometry posedb::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::HTTPLIB)
