posedb_library(NAME core
  SRCS status.cc logging.cc sha256.cc utf8.cc
  DEPS Threads::Threads)
