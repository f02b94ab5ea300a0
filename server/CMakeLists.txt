# Two binaries (launcher_main.cc says why): posedb, linked with --as-needed so that it depends
# on the geometry stack's shared libraries only, and posedb-full with everything. Building
# posedb builds both.
add_library(posedb_cli OBJECT cli_common.cc cli_poses.cc launcher.cc)
target_link_libraries(posedb_cli PUBLIC posedb::api posedb::jobs posedb::geometry posedb::core)

add_executable(posedb-full main.cc cli_render.cc cli_drop.cc cli_serve.cc cli_backup.cc
               cli_keys.cc cli_match.cc)
target_link_libraries(posedb-full PRIVATE posedb_cli posedb::api posedb::jobs posedb::storage
                      posedb::geometry posedb::core)
foreach(layer render physics vision storage)
  if(TARGET posedb_${layer})
    target_link_libraries(posedb-full PRIVATE posedb::${layer})
  endif()
endforeach()

add_executable(posedb launcher_main.cc)
target_link_libraries(posedb PRIVATE posedb_cli)
target_link_options(posedb PRIVATE LINKER:--as-needed)
add_dependencies(posedb posedb-full)

foreach(binary posedb posedb-full)
  target_compile_definitions(${binary} PRIVATE POSEDB_VERSION="${PROJECT_VERSION}")
endforeach()
