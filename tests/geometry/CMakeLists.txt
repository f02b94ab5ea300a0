posedb_test(NAME geometry_tests
  SRCS
    mesh_io_test.cc
    step_io_test.cc
    mesh_readers_test.cc
    mesh_topology_test.cc
    mass_properties_test.cc
    convex_hull_test.cc
    convex_hull_equality_test.cc
    polyhedron_test.cc
    stable_poses_test.cc
    pose_properties_test.cc
  DEPS posedb::geometry posedb::test_support)
