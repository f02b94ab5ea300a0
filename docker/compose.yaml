# docker compose -f docker/compose.yaml up --build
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
volumes:
  posedb-data:
