# ckcmd and ckcmctl for lab deployment. Build from the repository root:
#   docker build -f deploy/Dockerfile -t ckcm .
# Run (tokens are required: the daemon listens on every interface):
#   docker run --rm -p 50051:50051 --cap-add SYS_NICE \
#     -e CKCM_OPERATOR_TOKEN="$(openssl rand -hex 32)" \
#     -e CKCM_VIEWER_TOKEN="$(openssl rand -hex 32)" \
#     -v ckcm-data:/var/lib/ckcm ckcm
# TLS: mount a certificate and key and set CKCM__TLS__CERT_PATH / CKCM__TLS__KEY_PATH.

FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
# --locked: the image builds exactly the dependency versions of Cargo.lock.
RUN cargo build --release --locked -p ckcm-server -p ckcm-client --bins

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --home-dir /var/lib/ckcm ckcm \
    && mkdir -p /var/lib/ckcm /etc/ckcm \
    && chown ckcm /var/lib/ckcm
COPY --from=build /src/target/release/ckcmd /src/target/release/ckcmctl /usr/local/bin/
COPY deploy/ckcmd.docker.toml /etc/ckcm/ckcmd.toml
USER ckcm
VOLUME /var/lib/ckcm
EXPOSE 50051
# gRPC health needs no token, so the probe works with authentication on.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s \
    CMD ["ckcmctl", "--server", "http://127.0.0.1:50051", "--timeout", "2", "health"]
# SIGTERM (docker stop) stops every run safely, closes the recordings and exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["ckcmd", "--config", "/etc/ckcm/ckcmd.toml"]
