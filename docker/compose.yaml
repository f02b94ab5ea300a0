# docker compose -f docker/compose.yaml up --build
#   plain HTTP on port 8080, for one desk or behind a TLS proxy (the server logs a warning and
#   /healthz says "plaintext_exposed": true, since it binds to 0.0.0.0 in the container).
# docker compose -f docker/compose.yaml --profile tls up --build posedb-tls
#   HTTPS on port 8443 for the plant network: put the certificate (PEM, the server's first,
#   then any intermediates) in docker/tls/cert.pem and its key in docker/tls/key.pem. After
#   renewing them, `docker compose kill -s SIGHUP posedb-tls` reloads them; open connections
#   stay. To require camera certificates, add "--tls-client-ca", "/run/secrets/posedb-client-ca"
#   to the command, with the CA file as a third secret.
# docker compose -f docker/compose.yaml --profile postgres up --build postgres posedb-api posedb-worker
#   PostgreSQL 15, one API node (serve --workers 0) on port 8081 and two job workers (posedb
#   worker), all on one database (README: "PostgreSQL: more than one machine"). Set POSEDB_PG_PASSWORD
#   (default "posedb") before the first start; the data lives in volume posedb-pg. Scale the
#   workers with --scale posedb-worker=N. An existing SQLite volume moves over with
#   `posedb migrate` (README). The API node binds 0.0.0.0 and so asks for API keys; make the
#   first one (printed once) with
#   docker compose -f docker/compose.yaml --profile postgres run --rm --entrypoint posedb \
#     posedb-worker keys add --db postgresql://posedb:${POSEDB_PG_PASSWORD:-posedb}@postgres/posedb \
#     --role admin --name ops
services:
  posedb:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: posedb:latest
    ports:
      - "8080:8080"
    volumes:
      - posedb-data:/var/lib/posedb
    restart: unless-stopped
    stop_grace_period: 30s
  posedb-tls:
    profiles: [tls]
    image: posedb:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--tls-cert", "/run/secrets/posedb-cert", "--tls-key", "/run/secrets/posedb-key"]
    secrets: [posedb-cert, posedb-key]
    ports:
      - "8443:8080"
    volumes:
      - posedb-data:/var/lib/posedb
    healthcheck:
      # The certificate names the plant's host, not 127.0.0.1: -k skips the name check here.
      test: ["CMD", "curl", "-fsSk", "https://127.0.0.1:8080/healthz"]
      interval: 30s
      timeout: 3s
    restart: unless-stopped
    stop_grace_period: 30s
  postgres:
    profiles: [postgres]
    image: postgres:15
    environment:
      POSTGRES_USER: posedb
      POSTGRES_PASSWORD: ${POSEDB_PG_PASSWORD:-posedb}
      POSTGRES_DB: posedb
    volumes:
      - posedb-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "posedb", "-d", "posedb"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped
  posedb-api:
    profiles: [postgres]
    image: posedb:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    # The image's entrypoint names the SQLite file: replaced, with the database's URL.
    entrypoint: ["posedb", "serve", "--db", "postgresql://posedb:${POSEDB_PG_PASSWORD:-posedb}@postgres/posedb",
                 "--bind", "0.0.0.0", "--port", "8080", "--workers", "0"]
    depends_on:
      postgres:
        condition: service_healthy
    ports:
      - "8081:8080"
    # The image's HEALTHCHECK (curl /healthz on 8080) applies.
    restart: unless-stopped
    stop_grace_period: 30s
  posedb-worker:
    profiles: [postgres]
    image: posedb:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    entrypoint: ["posedb", "worker", "--db", "postgresql://posedb:${POSEDB_PG_PASSWORD:-posedb}@postgres/posedb"]
    depends_on:
      postgres:
        condition: service_healthy
    deploy:
      replicas: 2
    # A worker serves no HTTP: the image's curl check would fail, so none; a worker that dies
    # loses its jobs' leases to the others, and restart brings it back.
    healthcheck:
      disable: true
    restart: unless-stopped
    # SIGTERM drains: running jobs get --grace-s (20 s), the rest go back to the queue.
    stop_grace_period: 30s
secrets:
  posedb-cert:
    file: ./tls/cert.pem
  posedb-key:
    file: ./tls/key.pem
volumes:
  posedb-data:
  posedb-pg:
