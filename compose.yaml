# pathchase, distributed: one Redis (AOF, fsync always), API replicas without workers, and
# workers that scale:  docker compose up -d --scale worker=4
# Set PATHCHASE_API_TOKEN in the environment (or an .env file) to require a bearer token.
services:
  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "always", "--save", ""]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    build: .
    image: pathchase
    init: true
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--queue", "redis://redis:6379/0", "--workers", "0"]
    environment:
      PATHCHASE_API_TOKEN: ${PATHCHASE_API_TOKEN:-}
      PATHCHASE_MAX_QUEUED: "1000"
    ports:
      - "8000:8000"
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    build: .
    image: pathchase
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
      replicas: 2
    restart: unless-stopped

volumes:
  redis-data:
