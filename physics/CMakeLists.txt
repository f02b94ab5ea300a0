# Drop-test simulation. Bullet (double precision: pkg-config bullet-float64) lives only in
# drop_simulation.cc (docs/STYLE.md rule 3).
posedb_library(NAME physics
  SRCS
    rigid_body.cc
    drop_simulation.cc
    drop_statistics.cc
    landing_estimate.cc
  DEPS posedb::geometry posedb::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::BULLET Threads::Threads)
