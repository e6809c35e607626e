# Prometheus scraping ckcmd's /metrics (docs/metrics.md).
#
#   prometheus --config.file=deploy/prometheus/prometheus.yml
#
# ckcmd observes itself once a second, so scraping faster than 1 s shows nothing new;
# 5 s is plenty for the dashboard (deploy/grafana/ckcm.json). In compose the target is
# the service name: `ckcmd:9464` (deploy/compose.yaml publishes the port).
global:
  scrape_interval: 5s
  scrape_timeout: 4s
  evaluation_interval: 5s

scrape_configs:
  - job_name: ckcmd
    metrics_path: /metrics
    static_configs:
      - targets: ["127.0.0.1:9464"]
