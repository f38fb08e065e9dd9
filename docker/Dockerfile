# gelfem in a Debian container, installed exactly as the README does (apt stack + venv).
#   podman build --pull=never --build-arg DEBIAN=bookworm -t gelfem -f docker/Dockerfile .
#   podman run --rm gelfem                      # runs the main demo
#   podman run --rm gelfem bash docker/install.sh test
ARG DEBIAN=bookworm
FROM docker.io/library/debian:${DEBIAN}
ENV DEBIAN_FRONTEND=noninteractive LC_ALL=C.UTF-8 OMPI_ALLOW_RUN_AS_ROOT=1 \
    OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_tcp_if_include=lo
WORKDIR /opt/gelfem
# the Debian stack first, so that code changes do not reinstall it
COPY docker/install.sh docker/install.sh
RUN bash docker/install.sh apt
# the host's extra CA certificates (a TLS-intercepting proxy), if the builder put any there
COPY docker/certs/ /usr/local/share/ca-certificates/
RUN update-ca-certificates >/dev/null 2>&1 || true
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt
COPY . .
RUN bash docker/install.sh none
CMD ["bash", "docker/install.sh", "demo"]
