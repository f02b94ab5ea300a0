add_executable(posedb main.cc cli_common.cc cli_poses.cc cli_render.cc cli_drop.cc cli_serve.cc
               cli_backup.cc cli_keys.cc cli_match.cc)
target_link_libraries(posedb PRIVATE posedb::api posedb::jobs posedb::storage posedb::geometry
                      posedb::core)
target_compile_definitions(posedb PRIVATE POSEDB_VERSION="${PROJECT_VERSION}")
foreach(layer render physics vision storage)
  if(TARGET posedb_${layer})
    target_link_libraries(posedb PRIVATE posedb::${layer})
  endif()
endforeach()
