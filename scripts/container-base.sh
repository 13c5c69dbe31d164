#!/usr/bin/env bash
# The base image to build the Dockerfile FROM (its PYTHON_IMAGE), printed on stdout, in the
# podman storage of scripts/rootless-podman.sh's user:
#   1. PATHCHASE_PYTHON_IMAGE when set (nothing else is checked);
#   2. the Dockerfile's default (python:3.12-slim-bookworm) when it is there or can be pulled;
#   3. otherwise localhost/pathchase-base:bookworm, a Debian 12 minbase with python3 and
#      python3-venv made here by debootstrap from Debian's mirror (root needed), cached as a
#      tarball under PATHCHASE_BASE_CACHE (default /var/cache/pathchase) when that is writable.
# Exit code 3 when no base can be had (the reason on stderr).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

DEFAULT=python:3.12-slim-bookworm
LOCAL=localhost/pathchase-base:bookworm
CACHE=${PATHCHASE_BASE_CACHE:-/var/cache/pathchase}
TARBALL=$CACHE/debian-bookworm-minbase-python3.tar
MIRROR=${PATHCHASE_DEBIAN_MIRROR:-http://deb.debian.org/debian}

podman_() { bash scripts/rootless-podman.sh podman "$@"; }
say() { echo "container-base: $*" >&2; }

if [ -n "${PATHCHASE_PYTHON_IMAGE:-}" ]; then
    echo "$PATHCHASE_PYTHON_IMAGE"
    exit 0
fi
for image in "$DEFAULT" "$LOCAL"; do
    if podman_ image exists "$image"; then
        echo "$image"
        exit 0
    fi
done
# No registry answers on some machines: give up on the pull quickly, not after minutes of retries.
if timeout 90 bash scripts/rootless-podman.sh podman pull --retry 0 --quiet "docker.io/library/$DEFAULT" >/dev/null 2>&1; then
    echo "$DEFAULT"
    exit 0
fi
say "$DEFAULT cannot be pulled: making $LOCAL from Debian's mirror"

make_tarball() {  # $1: the tarball to write
    command -v debootstrap >/dev/null || { say "debootstrap is missing (scripts/system-deps.sh installs it)"; exit 3; }
    [ "$(id -u)" -eq 0 ] || { say "debootstrap needs root; or set PATHCHASE_PYTHON_IMAGE to a Debian-based image with python3 and venv"; exit 3; }
    local root
    root=$(mktemp -d /var/tmp/pathchase-base.XXXXXX)
    trap 'rm -rf "$root"' RETURN
    local start=$SECONDS
    debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$root" "$MIRROR" >"$root.log" 2>&1 \
        || { say "debootstrap failed:"; tail -20 "$root.log" >&2; rm -f "$root.log"; exit 3; }
    rm -f "$root.log"
    # What Debian's own container images leave out: documentation, manuals, translations, apt's lists.
    cat >"$root/etc/dpkg/dpkg.cfg.d/excludes" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
EOF
    cat >"$root/etc/apt/sources.list" <<EOF
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb ${MIRROR%/debian}/debian-security bookworm-security main
EOF
    find "$root/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
    rm -rf "$root"/usr/share/man/* "$root"/usr/share/info/* "$root"/usr/share/locale/* \
        "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/* "$root"/var/log/*.log "$root"/var/cache/debconf/*-old
    tar --numeric-owner -C "$root" --exclude='./dev/*' --exclude='./proc/*' --exclude='./sys/*' -cf "$1.part" .
    mv "$1.part" "$1"
    say "debootstrap base made in $(( SECONDS - start )) s ($(du -m "$1" | cut -f1) MB)"
}

if [ ! -s "$TARBALL" ]; then
    if mkdir -p "$CACHE" 2>/dev/null && [ -w "$CACHE" ]; then
        make_tarball "$TARBALL"
    else
        TARBALL=$(mktemp /var/tmp/pathchase-base.XXXXXX.tar)
        trap 'rm -f "$TARBALL"' EXIT
        make_tarball "$TARBALL"
    fi
else
    say "using the cached $TARBALL"
fi
podman_ import --quiet \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV LANG=C.UTF-8' \
    --change 'CMD ["/bin/bash"]' \
    - "$LOCAL" <"$TARBALL" >/dev/null
echo "$LOCAL"
