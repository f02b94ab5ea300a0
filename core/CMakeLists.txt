# Core depends on nothing of posedb. libpng and libdeflate (its fast path for plain 8-bit PNGs)
# live only in png.cc, linked PRIVATE (docs/STYLE.md rule 3), so that render/ and vision/ share
# one PNG module.
posedb_library(NAME core
  SRCS status.cc logging.cc sha256.cc png.cc random.cc utf8.cc
  DEPS Threads::Threads
  PRIVATE_DEPS PNG::PNG PkgConfig::LIBDEFLATE)
