#!/usr/bin/env bash
# Debian packages the test suite needs, installed when missing: a real redis-server (the
# service's distributed-mode tests), Chromium (tests/browser drives /usr/bin/chromium with
# Playwright; `playwright install` is never run), and for tests/container rootless podman with
# runc (uidmap: newuidmap; catatonit: compose's `init: true`; netavark and aardvark-dns: the
# compose network and its names; iptables: netavark's firewall driver, which Debian's netavark
# does not pull in, and without which every container on a compose network fails to start with
# "netavark: Permission denied"; slirp4netns: the containers' network) and debootstrap (a base
# image where no registry answers). As root, or through passwordless sudo; otherwise it says
# what is missing and the tests that need it fail (CI) or skip (elsewhere).
set -euo pipefail
missing=()
command -v redis-server >/dev/null 2>&1 || missing+=(redis-server)
[ -x /usr/bin/chromium ] || missing+=(chromium)
command -v podman >/dev/null 2>&1 || missing+=(podman)
command -v runc >/dev/null 2>&1 || missing+=(runc)
command -v newuidmap >/dev/null 2>&1 || missing+=(uidmap)
command -v slirp4netns >/dev/null 2>&1 || missing+=(slirp4netns)
command -v debootstrap >/dev/null 2>&1 || missing+=(debootstrap)
[ -x /usr/libexec/podman/catatonit ] || [ -x /usr/bin/catatonit ] || missing+=(catatonit)
[ -x /usr/lib/podman/netavark ] || missing+=(netavark)
[ -x /usr/lib/podman/aardvark-dns ] || missing+=(aardvark-dns)
[ -x /usr/sbin/iptables ] || command -v iptables >/dev/null 2>&1 || missing+=(iptables)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
    sudo=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo=(sudo -n)
else
    echo "system-deps: missing Debian packages: ${missing[*]} (install them as root: apt-get install ${missing[*]})" >&2
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "system-deps: no apt-get here; install ${missing[*]} with this system's package manager" >&2
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update
"${sudo[@]}" apt-get install -y "${missing[@]}"
