#!/bin/bash
# Run the test suite inside a Debian image of the *other* release (Debian 12 <-> 13),
# built with podman from docker/Dockerfile (PLATFORM.md: no registry, base image made with
# debootstrap, runc runtime). Proves the dolfinx 0.5.2 / 0.9.0 compatibility on one machine.
#   bash docker/cross_release.sh            # the other release
#   bash docker/cross_release.sh trixie     # a given release
# Without the tests marked heavy (tests/heavy.txt, the longest; they run on the host) and
# without the demo; GELFEM_CROSS_FULL=1 runs the whole suite and then the demo.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "[gelfem cross-release] $*"; }
here=$(. /etc/os-release && echo "$VERSION_CODENAME")
rel="${1:-$([ "$here" = bookworm ] && echo trixie || echo bookworm)}"
need=""
for p in podman buildah runc debootstrap; do command -v "$p" >/dev/null || need="$need $p"; done
if [ -n "$need" ]; then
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
if ! podman image exists "docker.io/library/debian:$rel"; then
    root="/var/tmp/gelfem-rootfs-$rel"
    if [ ! -x "$root/bin/bash" ]; then
        say "debootstrap $rel (about a minute)"
        rm -rf "$root"
        debootstrap --variant=minbase "$rel" "$root" http://deb.debian.org/debian >/dev/null
    fi
    say "importing the $rel base image"
    tar -C "$root" -c . | podman import - "docker.io/library/debian:$rel" >/dev/null
fi
# a TLS-intercepting proxy on the host: hand its CA certificates to the build
cp /usr/local/share/ca-certificates/*.crt docker/certs/ 2>/dev/null || true
say "building gelfem:$rel from docker/Dockerfile"
podman build --pull=never --build-arg DEBIAN="$rel" -t "gelfem:$rel" -f docker/Dockerfile . 
full="${GELFEM_CROSS_FULL:-}"
select=(-m "not heavy"); what="without the heavy tests"
[ -n "$full" ] && select=() && what="whole"
say "running the test suite in gelfem:$rel ($what)"
# the container's JIT (FFCx/CFFI) and matplotlib caches live on the host between runs, as the
# host's own ~/.cache does: a warm cache saves the form compilations (~5 s of a 15 s test)
cache="/var/tmp/gelfem-cache-$rel"; mkdir -p "$cache"
podman run --rm -e CI="${CI:-true}" -v "$cache:/root/.cache" "gelfem:$rel" \
    bash -c '.venv/bin/python -c "import dolfinx; print(\"dolfinx\", dolfinx.__version__)" && "$@"' _ \
    .venv/bin/python -m pytest -q -ra -p no:cacheprovider --durations=15 "${select[@]}" tests
if [ -n "$full" ]; then
    say "running the demo in gelfem:$rel"
    podman run --rm -e CI="${CI:-true}" "gelfem:$rel"
fi
