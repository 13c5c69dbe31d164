# Redis for compose.yaml's distributed mode, from Debian's redis-server: for machines that reach
# Debian's mirror but no container registry (where `redis:7` cannot be pulled).
#   podman build --format docker -f docker/redis.Dockerfile -t pathchase-redis docker
# BASE_IMAGE: any Debian 12 image (scripts/container-base.sh makes one from the mirror).
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}
# A fixed uid:gid (10002) for the redis user the package would otherwise create at random
RUN groupadd --system --gid 10002 redis \
    && useradd --system --uid 10002 --gid 10002 --home-dir /var/lib/redis --shell /usr/sbin/nologin redis \
    && apt-get update \
    && apt-get install -y --no-install-recommends redis-server=5:7.0.* \
    && rm -rf /var/lib/apt/lists/* \
    && mkdir -p /data && chown redis:redis /data
USER 10002:10002
WORKDIR /data
VOLUME ["/data"]
EXPOSE 6379
HEALTHCHECK --interval=5s --timeout=3s --retries=10 CMD ["redis-cli", "ping"]
# Every write on disk before it is acknowledged (the queue's jobs survive a restart); no RDB snapshots.
CMD ["redis-server", "--bind", "0.0.0.0", "--protected-mode", "no", "--dir", "/data", "--appendonly", "yes", "--appendfsync", "always", "--save", ""]
