#!/usr/bin/env bash
# Rootless podman for the container tests and the image build, as a dedicated non-root user.
#
#   scripts/rootless-podman.sh podman ARGS...   run podman (or any command) as that user
#   scripts/rootless-podman.sh --stage SRC      copy the directory SRC (a git work tree: its files
#                                               that git does not ignore) into a fresh directory
#                                               the user owns, a build context it can read; prints it
#   scripts/rootless-podman.sh --home           prints the user's home (its podman storage is there)
#
# Why a dedicated user: rootful podman cannot start a container on these machines (no
# CAP_SYS_RESOURCE, so the runtimes fail setting RLIMIT_NPROC / RLIMIT_NOFILE), while rootless
# podman with runc can. As root, the first call creates the user (PATHCHASE_PODMAN_USER, default
# pathchase-podman, home under /home), its /etc/subuid and /etc/subgid range and its podman
# configuration (runc, cgroupfs, no systemd); later calls only check them. As any other user,
# commands run as that user, whose own podman must already work rootless.
set -euo pipefail

USER_NAME=${PATHCHASE_PODMAN_USER:-pathchase-podman}
SUB_COUNT=65536

die() { echo "rootless-podman: $*" >&2; exit 2; }

# A free range of SUB_COUNT ids in an /etc/sub[ug]id file: past every range already there.
free_range_start() {
    local file=$1 start=100000 s c
    while IFS=: read -r _ s c; do
        [[ $s =~ ^[0-9]+$ && $c =~ ^[0-9]+$ ]] || continue
        (( s + c > start )) && start=$(( s + c ))
    done < <(cat "$file" 2>/dev/null || true)
    echo "$start"
}

setup_user() {
    # Home under /home: rootless podman cannot use its own networks (compose's) for a user whose
    # home is under /var/lib, which its rootless network namespace hides.
    if ! getent passwd "$USER_NAME" >/dev/null; then
        useradd --system --create-home --home-dir "/home/$USER_NAME" --shell /usr/sbin/nologin "$USER_NAME"
    fi
    local file
    for file in /etc/subuid /etc/subgid; do
        touch "$file"
        if ! grep -q "^$USER_NAME:" "$file"; then
            echo "$USER_NAME:$(free_range_start "$file"):$SUB_COUNT" >> "$file"
        fi
    done
    HOME_DIR=$(getent passwd "$USER_NAME" | cut -d: -f6)
    case $HOME_DIR in /var/lib/*) die "$USER_NAME's home $HOME_DIR is under /var/lib: move it (usermod -m -d /home/$USER_NAME $USER_NAME)" ;; esac
    USER_ID=$(id -u "$USER_NAME")
    # No systemd user session here: a runtime directory of its own, made by hand.
    RUN_DIR=/run/user/$USER_ID
    if [ ! -d "$RUN_DIR" ]; then
        install -d -m 700 -o "$USER_NAME" -g "$(id -g "$USER_NAME")" "$RUN_DIR"
    fi
    local conf=$HOME_DIR/.config/containers/containers.conf
    if [ ! -f "$conf" ]; then
        runuser -u "$USER_NAME" -- mkdir -p "$HOME_DIR/.config/containers"
        # crun fails on the rootless cgroup set-up here, runc works; without systemd: cgroupfs, file events
        runuser -u "$USER_NAME" -- tee "$conf" >/dev/null <<'EOF'
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"

[containers]
log_driver = "k8s-file"
EOF
    fi
    local storage=$HOME_DIR/.config/containers/storage.conf
    if [ ! -f "$storage" ]; then
        # podman picks vfs (a full copy of every layer) unless told; the kernel's overlay works rootless
        printf '[storage]\ndriver = "overlay"\n' | runuser -u "$USER_NAME" -- tee "$storage" >/dev/null
    fi
}

if [ "$(id -u)" -eq 0 ]; then
    command -v runuser >/dev/null || die "runuser (util-linux) is missing"
    setup_user
    as_user=(runuser -u "$USER_NAME" -- env -u XDG_SESSION_ID "HOME=$HOME_DIR" "USER=$USER_NAME" "LOGNAME=$USER_NAME"
             "XDG_RUNTIME_DIR=$RUN_DIR" "XDG_CONFIG_HOME=$HOME_DIR/.config" "XDG_DATA_HOME=$HOME_DIR/.local/share")
else
    HOME_DIR=$HOME
    as_user=()
fi

case "${1:-}" in
    "") die "usage: $0 podman ARGS... | --stage SRC | --home" ;;
    --home)
        echo "$HOME_DIR" ;;
    --stage)
        src=${2:?--stage needs a directory}
        [ -d "$src" ] || die "--stage $src: not a directory"
        dest=$("${as_user[@]}" mktemp -d "$HOME_DIR/context.XXXXXX")
        # the user may not read SRC (a clone under a private temporary directory): root reads, the
        # user writes. A git work tree gives its files less what .gitignore names (no venvs).
        if git -C "$src" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
            git -C "$src" ls-files -z --cached --others --exclude-standard \
                | tar -C "$src" --null --ignore-failed-read -T - -c 2>/dev/null | "${as_user[@]}" tar -C "$dest" -x
        else
            tar -C "$src" -c . | "${as_user[@]}" tar -C "$dest" -x
        fi
        echo "$dest" ;;
    *)
        cd "$HOME_DIR"  # the caller's working directory may be closed to the user
        exec "${as_user[@]}" "$@" ;;
esac
