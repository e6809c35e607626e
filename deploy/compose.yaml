# ckcmd with ckcm-plant as its remote rig (`lab`, lockstep), from one image:
#   docker build -f deploy/Dockerfile -t ckcm .
#   export CKCM_OPERATOR_TOKEN=$(openssl rand -hex 32) CKCM_VIEWER_TOKEN=$(openssl rand -hex 32)
#   docker compose -f deploy/compose.yaml up -d     (or docker-compose)
#   (on a lab PC add -f deploy/compose.realtime.yaml: rtprio and memlock limits)
#   ckcmctl --token "$CKCM_OPERATOR_TOKEN" paper --rig lab
# The rig protocol's UDP port stays on the compose network; gRPC, /metrics and the
# Foxglove live view are published on loopback only (put TLS in front before publishing
# gRPC further: docs/deployment.md; /metrics and the live view have no authentication:
# docs/metrics.md, docs/foxglove.md, tunnel them). A Prometheus on the host scrapes
# 127.0.0.1:9464 (deploy/prometheus/prometheus.yml).

services:
  ckcmd:
    image: ${CKCM_IMAGE:-ckcm}
    command: ["--config", "/etc/ckcm/ckcmd.compose.toml"]
    entrypoint: ["ckcmd"]
    environment:
      CKCM_OPERATOR_TOKEN: ${CKCM_OPERATOR_TOKEN:?set CKCM_OPERATOR_TOKEN}
      CKCM_VIEWER_TOKEN: ${CKCM_VIEWER_TOKEN:?set CKCM_VIEWER_TOKEN}
    volumes:
      - ./ckcmd.compose.toml:/etc/ckcm/ckcmd.compose.toml:ro
      - ckcm-data:/var/lib/ckcm
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:9464:9464"
      # Foxglove: open ws://127.0.0.1:8765 in the app, layout deploy/foxglove/ckcm-layout.json.
      - "127.0.0.1:8765:8765"
    # SCHED_FIFO and mlockall for REALTIME runs (effective for the non-root user only
    # where the runtime grants ambient capabilities, or with the limits of
    # compose.realtime.yaml; otherwise ckcmd warns once and runs at normal priority).
    cap_add: [SYS_NICE, IPC_LOCK]
    depends_on: [plant]
    stop_signal: SIGTERM
    stop_grace_period: 30s
    restart: unless-stopped

  plant:
    image: ${CKCM_IMAGE:-ckcm}
    entrypoint: ["ckcm-plant", "--listen", "0.0.0.0:7700", "--mode", "lockstep"]
    # No healthcheck: the image's probes ckcmd's gRPC, which this service does not serve.
    healthcheck:
      disable: true
    expose: ["7700/udp"]
    stop_signal: SIGTERM
    restart: unless-stopped

volumes:
  ckcm-data:
