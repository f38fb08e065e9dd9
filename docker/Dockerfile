# gelfem in a Debian container, installed exactly as docker/install.sh does (apt stack + venv).
# No registry is needed: `bash docker/base_image.sh` makes the base image (docker/README.md).
#   podman build --pull=never -t gelfem -f docker/Dockerfile .
#   podman run --rm gelfem                        # runs the main demo
#   podman build --pull=never --build-arg TEST=yes -t gelfem-test -f docker/Dockerfile .
#   podman run --rm gelfem-test                   # the test suite, ParaView baked in
ARG DEBIAN=bookworm
FROM docker.io/library/debian:${DEBIAN}
# TEST=yes: also ParaView, pvpython and xvfb (the test suite drives them; ~1 GB), installed
# here once instead of by every `install.sh test` run
ARG TEST=no
ENV DEBIAN_FRONTEND=noninteractive LC_ALL=C.UTF-8 OMPI_ALLOW_RUN_AS_ROOT=1 \
    OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_tcp_if_include=lo GELFEM_IMAGE_TEST=${TEST}
WORKDIR /opt/gelfem
ENV PATH=/opt/gelfem/.venv/bin:$PATH
# the Debian stack first, so that code changes do not reinstall it
COPY docker/install.sh docker/install.sh
RUN if [ "$TEST" = yes ]; then bash docker/install.sh apt-test; else bash docker/install.sh apt; fi
# the host's extra CA certificates (a TLS-intercepting proxy), if the builder put any there
COPY docker/certs/ /usr/local/share/ca-certificates/
RUN update-ca-certificates >/dev/null 2>&1 || true
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt
COPY . .
RUN bash docker/install.sh none
CMD if [ "$GELFEM_IMAGE_TEST" = yes ]; then bash docker/install.sh test; else bash docker/install.sh demo; fi
