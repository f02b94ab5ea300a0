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
    routes_cameras.cc
    routes_match.cc
    camera_json.cc
    match_json.cc
    routes_keys.cc
    auth.cc
    shed_queue.cc
    request_framing.cc
    connection.cc
    tls.cc
    ${embedded_sources}
  DEPS posedb::matching posedb::jobs posedb::storage posedb::physics posedb::vision posedb::geometry posedb::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto)
