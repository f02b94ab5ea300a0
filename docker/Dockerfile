# posedb: multi-stage build on Debian 12. Build context: the repository root
#   docker build -f docker/Dockerfile -t posedb .
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config ca-certificates \
      libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libpq-dev libassimp-dev libcgal-dev \
      libgmp-dev libmpfr-dev libeigen3-dev libosmesa6-dev libopencv-dev libbullet-dev \
      libpng-dev libjpeg-dev libdeflate-dev libssl-dev \
      libocct-data-exchange-dev libocct-modeling-algorithms-dev libocct-modeling-data-dev \
      libocct-foundation-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DPOSEDB_BUILD_TESTS=OFF -DPOSEDB_BUILD_BENCH=OFF \
 && cmake --build /build --target posedb \
 && strip /build/server/posedb /build/server/posedb-full /build/server/libposedb_step.so

# The runtime image: the shared libraries posedb links, no compilers, no -dev packages.
FROM debian:12-slim
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libcpp-httplib0.11 libsqlite3-0 libpq5 libassimp5 libgmp10 libmpfr6 libosmesa6 \
      libopencv-core406 libopencv-imgproc406 libopencv-calib3d406 \
      libbullet3.24 libpng16-16 libdeflate0 libjpeg62-turbo libssl3 curl \
      libocct-data-exchange-7.6 libocct-modeling-algorithms-7.6 libocct-modeling-data-7.6 \
      libocct-foundation-7.6 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/posedb --shell /usr/sbin/nologin posedb \
 && mkdir -p /var/lib/posedb && chown posedb:posedb /var/lib/posedb
# posedb runs `poses` and the mesh parser itself and hands every other command to
# posedb-full, which it looks for in its own folder. The camera client (posedb-watch, with
# OpenCV's video libraries) belongs on the cell PC, not in the server's image. The STEP/IGES
# reader (OpenCASCADE) is a module the parser opens from the same folder on the first CAD file.
COPY --from=build /build/server/posedb /build/server/posedb-full \
     /build/server/libposedb_step.so /usr/local/bin/
USER posedb
WORKDIR /var/lib/posedb
VOLUME ["/var/lib/posedb"]
EXPOSE 8080
# Plain HTTP; a container serving --tls-cert overrides it with https (docker/compose.yaml).
HEALTHCHECK --interval=30s --timeout=3s CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# SIGTERM drains: running jobs get their grace period, leases go back, the WAL is checkpointed.
STOPSIGNAL SIGTERM
ENTRYPOINT ["posedb", "serve", "--db", "/var/lib/posedb/posedb.sqlite", "--bind", "0.0.0.0", "--port", "8080"]
