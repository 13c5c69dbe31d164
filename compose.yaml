# pathchase, distributed: one Redis (AOF, fsync always), an API without workers, and workers
# that scale:  podman-compose up -d --scale worker=4   (docker compose up -d --scale worker=4)
# docs/deployment.md: building without a registry, the token, CORS, data, upgrades.
# Environment (or an .env file beside this one):
#   PATHCHASE_API_TOKEN      when set, /v1 requires `Authorization: Bearer <token>`
#   PATHCHASE_CORS_ORIGINS   comma-separated origins allowed by CORS
#   PATHCHASE_PORT           the host port of the API (8000)
#   PATHCHASE_PYTHON_IMAGE   the base of the pathchase image (python:3.12-slim-bookworm)
#   PATHCHASE_BASE_IMAGE     the base of the Redis image (debian:bookworm-slim)
#   PATHCHASE_IMAGE, PATHCHASE_REDIS_IMAGE   the images' names (pathchase, pathchase-redis)
services:
  redis:
    build:
      context: docker
      dockerfile: redis.Dockerfile
      args:
        BASE_IMAGE: ${PATHCHASE_BASE_IMAGE:-debian:bookworm-slim}
    image: ${PATHCHASE_REDIS_IMAGE:-pathchase-redis}
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    build:
      context: .
      args:
        PYTHON_IMAGE: ${PATHCHASE_PYTHON_IMAGE:-python:3.12-slim-bookworm}
    image: ${PATHCHASE_IMAGE:-pathchase}
    init: true
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--queue", "redis://redis:6379/0", "--workers", "0"]
    environment:
      PATHCHASE_API_TOKEN: ${PATHCHASE_API_TOKEN:-}
      PATHCHASE_CORS_ORIGINS: ${PATHCHASE_CORS_ORIGINS:-}
      PATHCHASE_MAX_QUEUED: "1000"
    ports:
      - "${PATHCHASE_PORT:-8000}:8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status == 200 else 1)"]
      interval: 15s
      timeout: 3s
      retries: 3
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    build:
      context: .
      args:
        PYTHON_IMAGE: ${PATHCHASE_PYTHON_IMAGE:-python:3.12-slim-bookworm}
    image: ${PATHCHASE_IMAGE:-pathchase}
    init: true
    command: ["worker", "--queue", "redis://redis:6379/0"]
    healthcheck:
      disable: true  # no HTTP server in a worker
    depends_on:
      redis:
        condition: service_healthy
      api:
        condition: service_started
    deploy:
      mode: replicated  # podman-compose reads replicas only with the mode spelled out
      replicas: 2
    restart: unless-stopped

volumes:
  redis-data:
