#!/bin/bash
# Run the test suite inside a Debian image of the *other* release (Debian 12 <-> 13),
# built with podman from docker/Dockerfile (no image registry: docker/base_image.sh makes the
# base image with debootstrap and sets podman up with the runc runtime; docker/README.md).
# Proves the dolfinx 0.5.2 / 0.9.0 compatibility on one machine.
#   bash docker/cross_release.sh            # the other release
#   bash docker/cross_release.sh trixie     # a given release
# Without the tests marked heavy (tests/heavy.txt, the longest; they run on the host) and
# without the demo; GELFEM_CROSS_FULL=1 runs the whole suite and then the demo.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "[gelfem cross-release] $*"; }
here=$(. /etc/os-release && echo "$VERSION_CODENAME")
rel="${1:-$([ "$here" = bookworm ] && echo trixie || echo bookworm)}"
conf_line=$(bash docker/base_image.sh "$rel")  # the local debian:$rel image (exit 2: what is missing)
eval "$conf_line"                               # export CONTAINERS_CONF=...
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
