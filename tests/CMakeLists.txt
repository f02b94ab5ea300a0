include(GoogleTest)
find_package(GTest REQUIRED)

add_subdirectory(core)
add_subdirectory(geometry)
foreach(layer render physics vision storage)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
add_subdirectory(matching)
add_subdirectory(jobs)
add_subdirectory(api)
add_subdirectory(server)

# The layer graph of docs/DESIGN.md section 4, checked on every test run.
add_test(NAME LayerIncludes COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers)
set_tests_properties(LayerIncludes PROPERTIES LABELS unit)
# Every C++ file is formatted as .clang-format says (docs/STYLE.md rule 23).
add_test(NAME Formatting COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format)
set_tests_properties(Formatting PROPERTIES LABELS unit)

# openapi.yaml lints clean and the real server's responses match it (Node; scripts/test runs
# `npm ci` in tests/contract first).
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME ContractOpenApi
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/contract/openapi.test.mjs)
  set_tests_properties(ContractOpenApi PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>"
    LABELS integration
    TIMEOUT 300)
endif()

# Fault tests (tests/fault): SIGKILL during uploads and jobs, restarts, integrity checks. The
# short form runs here; `tests/fault/kill_restart.sh 200` is the long run.
find_program(SQLITE3_EXECUTABLE sqlite3)
find_program(CURL_EXECUTABLE curl)
if(SQLITE3_EXECUTABLE AND CURL_EXECUTABLE)
  add_test(NAME FaultKillRestart COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/kill_restart.sh 20)
  set_tests_properties(FaultKillRestart PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>" LABELS fault TIMEOUT 600)
  # The database on a full tmpfs (skipped, exit 77, where mounting is not allowed); two
  # servers on one file with a frozen lease holder; SIGTERM under load.
  add_test(NAME FaultDiskFull COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/disk_full.sh)
  add_test(NAME FaultStaleWorker COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/stale_worker.sh)
  add_test(NAME FaultDrain COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/drain.sh)
  set_tests_properties(FaultDiskFull FaultStaleWorker PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>" LABELS fault TIMEOUT 180)
  # Three server lives, the last under a CPU hog.
  set_tests_properties(FaultDrain PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>" LABELS fault TIMEOUT 420)
  set_tests_properties(FaultDiskFull PROPERTIES SKIP_RETURN_CODE 77)
endif()
# kill -9 rounds of API nodes and workers on PostgreSQL (issue 17), on the cluster
# scripts/test starts (POSEDB_TEST_POSTGRES_URL); skipped (77) without one. The short form
# runs here; `tests/fault/pg_kill_rounds.sh 200` is the long run.
find_program(PSQL_EXECUTABLE psql)
if(PSQL_EXECUTABLE AND CURL_EXECUTABLE)
  add_test(NAME FaultPgKillRounds COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/pg_kill_rounds.sh 10)
  # A frozen worker, the maintenance leader, past its lease; PostgreSQL crashed and started
  # again under an API node and a worker (on a cluster of its own, from scripts/pg-cluster).
  add_test(NAME FaultPgStaleWorker COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/pg_stale_worker.sh)
  add_test(NAME FaultPgRestart COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/pg_restart.sh 3)
  set_tests_properties(FaultPgKillRounds FaultPgStaleWorker FaultPgRestart PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>" LABELS fault TIMEOUT 600
    SKIP_RETURN_CODE 77)
endif()

# The dashboard (web/index.html) in headless Chromium against the real server: upload, pose
# cards, jobs, drop chart, match tester (tests/browser; scripts/test runs `npm ci` there first).
# Screenshots go to tests/browser/artifacts/.
find_program(CHROMIUM_EXECUTABLE NAMES chromium chromium-browser)
if(NODE_EXECUTABLE AND CHROMIUM_EXECUTABLE)
  add_test(NAME BrowserDashboard
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard.test.mjs)
  set_tests_properties(BrowserDashboard PROPERTIES
    ENVIRONMENT "POSEDB_BINARY=$<TARGET_FILE:posedb>;POSEDB_CHROMIUM=${CHROMIUM_EXECUTABLE}"
    LABELS browser
    TIMEOUT 600)
endif()
