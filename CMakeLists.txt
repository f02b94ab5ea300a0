cmake_minimum_required(VERSION 3.25)
project(posedb VERSION 0.1.0 DESCRIPTION "Pose database for robotic pick and place" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Warnings are errors in the project's own builds (scripts/build and CI turn this on), not in a
# plain `cmake` build of a user, whose newer compiler may warn about more.
option(POSEDB_WERROR "Treat compiler warnings as errors" OFF)
option(POSEDB_BUILD_TESTS "Build the tests" ON)
option(POSEDB_BUILD_BENCH "Build the benchmarks" ON)
option(POSEDB_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)

add_compile_options(-Wall -Wextra)
# Clang checks the locking annotations of core/thread_annotations.h (GUARDED_BY, REQUIRES, ...)
# in every clang build, the fuzz build among them, and a violation fails it (docs/STYLE.md
# rule 16). GCC ignores the annotations.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_compile_options(-Wthread-safety -Werror=thread-safety)
endif()
if(POSEDB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "POSEDB_FUZZ needs clang: CC=clang CXX=clang++")
  endif()
  # Coverage counters in every posedb library, so the fuzzers are guided by its own code.
  add_compile_options(-fsanitize=fuzzer-no-link -gline-tables-only)
endif()
if(POSEDB_WERROR)
  add_compile_options(-Werror)
endif()

# Third-party libraries, all from Debian's packages (docs/DEBIAN-PACKAGES.md). They are
# found here, once, so that every layer's target can name them; each is linked PRIVATE by the
# one layer that owns it (docs/STYLE.md rule 3).
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(SQLite3 REQUIRED)
# libpq (Debian libpq-dev), the PostgreSQL client of storage/pg_db.cc.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
find_package(assimp REQUIRED)
find_package(CGAL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
# Debian builds libcpp-httplib.so with OpenSSL, and its pkg-config flags define
# CPPHTTPLIB_OPENSSL_SUPPORT, which changes the layout of its classes: every includer must see
# it (api/httplib_include.h checks). api/tls.cc calls OpenSSL itself.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(OpenSSL 3 REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
# OpenCASCADE (7.6 in Debian 12; its version file accepts only an exact request) for STEP and IGES, used only by geometry/step_io.cc (a shared module). Its
# config file appends definitions (HAVE_TBB, ...) to this directory's targets, which no posedb
# file needs: they are put back as they were. DataExchange needs the Visualization and
# ApplicationFramework components listed too, or its targets refer to missing ones.
get_directory_property(posedb_definitions COMPILE_DEFINITIONS)
find_package(OpenCASCADE REQUIRED COMPONENTS FoundationClasses ModelingData
             ModelingAlgorithms Visualization ApplicationFramework DataExchange)
set_directory_properties(PROPERTIES COMPILE_DEFINITIONS "${posedb_definitions}")

include(cmake/PosedbLibrary.cmake)

# Layers, lowest first (docs/DESIGN.md section 4): each folder is one library target.
add_subdirectory(core)
add_subdirectory(geometry)
foreach(layer render physics vision storage)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
add_subdirectory(matching)
add_subdirectory(jobs)
add_subdirectory(api)
add_subdirectory(server)

# Shapes, STL writing and paths shared by the tests and the benchmarks' data generators. Their
# meshes are in tests/data (meshes/ and manifest.tsv), inside the repository.
if(POSEDB_BUILD_TESTS OR POSEDB_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()

if(POSEDB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POSEDB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(POSEDB_FUZZ)
  add_subdirectory(fuzz)
endif()
