# Geometry depends on core alone. assimp lives only in mesh_io.cc and CGAL only in
# convex_hull.cc (docs/STYLE.md rule 3); Eigen is the vocabulary of the interface.
posedb_library(NAME geometry
  SRCS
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
  PRIVATE_DEPS assimp::assimp CGAL::CGAL)
