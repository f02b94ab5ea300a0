# Geometry depends on core alone. assimp lives only in mesh_io.cc, CGAL only in convex_hull.cc
# and OpenCASCADE only in step_io.cc (docs/STYLE.md rule 3); Eigen is the vocabulary of the
# interface.
posedb_library(NAME geometry
  SRCS
    cad_module.cc
    mesh_io.cc
    mesh_readers.cc
    mesh_topology.cc
    mass_properties.cc
    convex_hull.cc
    polyhedron.cc
    capture_regions.cc
    stable_poses.cc
    pose_frame.cc
    symmetry.cc
    part_analysis.cc
  DEPS posedb::core Eigen3::Eigen
  PRIVATE_DEPS assimp::assimp CGAL::CGAL ${CMAKE_DL_LIBS})
# cad_module.cc looks for the module beside the executable, and in the build tree as a last
# resort (the tests' executables live elsewhere).
target_compile_definitions(posedb_geometry PRIVATE
  POSEDB_STEP_MODULE_DIR="${CMAKE_BINARY_DIR}/server")

# step_io.cc is a shared module opened with dlopen (geometry/step_io.h says why), beside the
# posedb binaries. It links OpenCASCADE and no posedb library.
add_library(posedb_step MODULE step_io.cc)
target_include_directories(posedb_step PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(posedb_step SYSTEM PRIVATE ${OpenCASCADE_INCLUDE_DIR})
target_link_libraries(posedb_step PRIVATE Eigen3::Eigen Threads::Threads
  TKSTEP TKIGES TKXSBase TKMesh TKShHealing TKTopAlgo TKGeomAlgo TKBRep TKGeomBase TKG3d TKG2d
  TKMath TKernel)
target_compile_features(posedb_step PRIVATE cxx_std_20)
if(POSEDB_FUZZ)
  # No coverage counters in the module: their symbols live in the fuzzer executable, which does
  # not export them to what it opens with dlopen.
  target_compile_options(posedb_step PRIVATE -fno-sanitize=fuzzer-no-link)
endif()
set_target_properties(posedb_step PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/server
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
