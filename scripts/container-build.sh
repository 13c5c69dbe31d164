#!/usr/bin/env bash
# Builds the pathchase image (Dockerfile) and the Redis image of compose.yaml
# (docker/redis.Dockerfile) with rootless podman (scripts/rootless-podman.sh), from the base
# scripts/container-base.sh finds or makes, on a machine with or without a container registry:
#   scripts/container-build.sh [IMAGE [REDIS_IMAGE]]     (default pathchase, pathchase-redis)
# pip's CA bundle (PIP_CERT, else the global `cert` pip's configuration names) goes in as the build
# secret pip-ca when there is one. Docker format: OCI images drop HEALTHCHECK.
# Prints "build: <what> <seconds>" lines on stderr.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
IMAGE=${1:-pathchase}
REDIS_IMAGE=${2:-pathchase-redis}
podman_() { bash scripts/rootless-podman.sh podman "$@"; }

t=$SECONDS
base=$(bash scripts/container-base.sh)
echo "build: base $base $(( SECONDS - t )) s" >&2

ca=${PIP_CERT:-}
if [ -z "$ca" ]; then
    # `pip config get` reads one file only; `list` shows every file's (the last one wins)
    for py in "${PYTHON:-python3}" python3; do
        ca=$("$py" -m pip config list 2>/dev/null | sed -n "s/^global\.cert='\(.*\)'\$/\1/p" | tail -1)
        [ -n "$ca" ] && break
    done
fi
secret=()
if [ -n "$ca" ] && [ -r "$ca" ]; then
    secret=(--secret "id=pip-ca,src=$(readlink -f "$ca")")
fi

ctx=$(bash scripts/rootless-podman.sh --stage .)
trap 'bash scripts/rootless-podman.sh rm -rf "$ctx"' EXIT
t=$SECONDS
# host network: rootless builds reach the mirror and the index most simply through it
podman_ build --format docker --network host --build-arg "PYTHON_IMAGE=$base" "${secret[@]}" -t "$IMAGE" "$ctx" >&2
echo "build: $IMAGE $(( SECONDS - t )) s" >&2
t=$SECONDS
podman_ build --format docker --network host --build-arg "BASE_IMAGE=$base" -t "$REDIS_IMAGE" \
    -f "$ctx/docker/redis.Dockerfile" "$ctx/docker" >&2
echo "build: $REDIS_IMAGE $(( SECONDS - t )) s" >&2
# earlier builds of these tags, now untagged
podman_ image prune -f >/dev/null
