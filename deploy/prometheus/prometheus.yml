# Prometheus of the Docker Compose warehouse (docker-compose.yml): every
# service by its compose name, and every forklift container through the
# network alias "forklift" that each of them carries, so that forklifts added
# to the warehouse are found without editing this file (Docker's DNS answers
# one A record per container). Checked by `promtool check config`.
global:
  scrape_interval: 5s
  scrape_timeout: 4s
  evaluation_interval: 15s

scrape_configs:
  - job_name: gateway
    static_configs:
      - targets: ["gateway:9101"]
  - job_name: routing
    static_configs:
      - targets: ["routing:9102"]
  - job_name: allocation
    static_configs:
      - targets: ["allocation:9103"]
  - job_name: fleet-monitor
    static_configs:
      - targets: ["fleet-monitor:9104"]
  - job_name: forklift
    dns_sd_configs:
      - names: ["forklift"]
        type: A
        port: 9100
        refresh_interval: 5s
