# ckcmd, ckcmctl, ckcm-plant (the rig stand-in) and ckcm-sweep (a sweep shard, for the
# Kubernetes Job of deploy/k8s/) for lab deployment. Build from the
# repository root (BuildKit, the default builder since Docker 23):
#   docker build -f deploy/Dockerfile -t ckcm .
# Where the public registry is unreachable, point the bases at local images
# (deploy/check-image.sh makes them with debootstrap):
#   docker build --build-arg BUILDER_IMAGE=ckcm-local/rust:1.95-bookworm \
#     --build-arg RUNTIME_IMAGE=ckcm-local/bookworm:latest -f deploy/Dockerfile -t ckcm .
# Run (tokens are required: the daemon listens on every interface):
#   docker run --rm -p 50051:50051 -p 127.0.0.1:9464:9464 -p 127.0.0.1:8765:8765 \
#     --cap-add SYS_NICE --cap-add IPC_LOCK \
#     --ulimit rtprio=95 --ulimit memlock=-1 \
#     -e CKCM_OPERATOR_TOKEN="$(openssl rand -hex 32)" \
#     -e CKCM_VIEWER_TOKEN="$(openssl rand -hex 32)" \
#     -v ckcm-data:/var/lib/ckcm ckcm
# TLS: mount a certificate and key and set CKCM__TLS__CERT_PATH / CKCM__TLS__KEY_PATH.
# The rig stand-in: docker run --entrypoint ckcm-plant ckcm --listen 0.0.0.0:7700 ...
# (deploy/compose.yaml runs both). A sweep shard: --entrypoint ckcm-sweep (docs/kubernetes.md).
# docs/deployment.md has the lab-PC setup.

# The builder needs cargo and a C linker (gcc, libc6-dev); the runtime needs glibc only.
ARG BUILDER_IMAGE=rust:1.95-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

FROM ${BUILDER_IMAGE} AS build
WORKDIR /src
COPY . .
# --locked: the image builds exactly the dependency versions of Cargo.lock. The cache
# mounts keep the crate downloads and the compiled dependencies between builds, so a
# source change recompiles the workspace crates only; the binaries are copied out of the
# cached target dir in the same step. ckcm-plant is optional until its crate has the
# binary: the runtime stage copies whatever /out holds.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked -p ckcm-server -p ckcm-client -p ckcm-plant-sim -p ckcm-sweep --bins \
    && mkdir -p /out \
    && cp target/release/ckcmd target/release/ckcmctl target/release/ckcm-sweep /out/ \
    && if [ -x target/release/ckcm-plant ]; then cp target/release/ckcm-plant /out/; fi

FROM ${RUNTIME_IMAGE}
RUN useradd --system --uid 10001 --home-dir /var/lib/ckcm ckcm \
    && mkdir -p /var/lib/ckcm /etc/ckcm \
    && chown ckcm /var/lib/ckcm
COPY --from=build /out/ /usr/local/bin/
COPY deploy/ckcmd.docker.toml /etc/ckcm/ckcmd.toml
USER ckcm
VOLUME /var/lib/ckcm
# 50051: gRPC (ckcmd). 9464: Prometheus /metrics (ckcmd, docs/metrics.md). 8765: the
# Foxglove live view (no authentication: publish it on the host's loopback,
# docs/foxglove.md). 7700/udp: the rig protocol (ckcm-plant, when run as the rig).
EXPOSE 50051 9464 8765 7700/udp
# gRPC health needs no token, so the probe works with authentication on.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s \
    CMD ["ckcmctl", "--server", "http://127.0.0.1:50051", "--timeout", "2", "health"]
# SIGTERM (docker stop) stops every run safely, closes the recordings and exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["ckcmd", "--config", "/etc/ckcm/ckcmd.toml"]
