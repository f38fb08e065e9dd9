#!/bin/bash
# Make the local base image docker.io/library/debian:RELEASE that docker/Dockerfile starts
# from, without an image registry: debootstrap a minimal Debian tree (about a minute) and
# import it into podman. Also writes the containers.conf podman needs on these machines
# (runc as runtime, open-file limits) and prints the line to export it.
#   bash docker/base_image.sh            # this machine's Debian release
#   bash docker/base_image.sh trixie     # another release (Debian 13)
# Idempotent: an image that exists already is kept.
set -euo pipefail
say() { echo "[gelfem base image] $*" >&2; }
rel="${1:-$(. /etc/os-release && echo "$VERSION_CODENAME")}"
need=""
for p in podman runc debootstrap; do command -v "$p" >/dev/null || need="$need $p"; done
if [ -n "$need" ]; then
    if [ "$(id -u)" != 0 ]; then
        say "missing:$need; install them (as root: apt-get install -y podman buildah runc debootstrap)"
        exit 2
    fi
    say "apt-get install:$need"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq podman buildah runc debootstrap >/dev/null
fi
conf=/var/tmp/gelfem-containers.conf
cat > "$conf" <<'CONF'
[engine]
runtime = "runc"
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]
CONF
export CONTAINERS_CONF="$conf"
image="docker.io/library/debian:$rel"
if podman image exists "$image"; then
    say "$image exists"
else
    root="/var/tmp/gelfem-rootfs-$rel"
    if [ ! -x "$root/bin/bash" ]; then
        say "debootstrap $rel (about a minute)"
        rm -rf "$root"
        debootstrap --variant=minbase "$rel" "$root" >/dev/null  # Debian's default mirror
    fi
    say "importing the $rel base image as $image"
    tar -C "$root" -c . | podman import - "$image" >/dev/null
fi
echo "export CONTAINERS_CONF=$conf"
