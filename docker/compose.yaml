# docker compose -f docker/compose.yaml up --build
#   plain HTTP on port 8080, for one desk or behind a TLS proxy (the server logs a warning and
#   /healthz says "plaintext_exposed": true, since it binds to 0.0.0.0 in the container).
# docker compose -f docker/compose.yaml --profile tls up --build posedb-tls
#   HTTPS on port 8443 for the plant network: put the certificate (PEM, the server's first,
#   then any intermediates) in docker/tls/cert.pem and its key in docker/tls/key.pem. After
#   renewing them, `docker compose kill -s SIGHUP posedb-tls` reloads them; open connections
#   stay. To require camera certificates, add "--tls-client-ca", "/run/secrets/posedb-client-ca"
#   to the command, with the CA file as a third secret.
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
secrets:
  posedb-cert:
    file: ./tls/cert.pem
  posedb-key:
    file: ./tls/key.pem
volumes:
  posedb-data:
