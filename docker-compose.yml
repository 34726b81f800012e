# The paper's warehouse in containers (docs/deployment.md): routing, task
# allocation, the fleet monitor, the gateway, one container per forklift of
# sim/scenarios/paper-orders.json and Prometheus scraping them all.
#
#   make up                        # or: docker compose -p forklane up -d --build
#   curl -s localhost:8080/v1/fleet
#   make down                      # or: docker compose -p forklane down (-v: also the data)
#
# Works with Docker Compose v2 (`docker compose`) and Debian's docker-compose
# 1.29: no `version:` or `name:` key, no v2-only key. Settings (environment):
#   FORKLANE_TIME_SCALE       warehouse seconds per wall second (default 20)
#   FORKLANE_HTTP_PORT        published REST port of the gateway (default 127.0.0.1:8080)
#   FORKLANE_PROMETHEUS_PORT  published port of Prometheus (default 127.0.0.1:9090)
#   FORKLANE_MOTION           forklifts' motion, physical or ideal (default physical)
#   FORKLANE_CLOCK_EPOCH      an explicit clock epoch, Unix seconds (default: kept in the clock volume)
#   FORKLANE_BASE_IMAGE       base of the images (default debian:bookworm-slim;
#                             deploy/make-base-image.sh makes it where no registry is reachable)
#
# The shared warehouse clock: clock-init writes the epoch once into the volume
# "clock"; every other process reads it with --flagfile and gets the time
# scale on its command line.

x-app: &app
  image: forklane/forklane:local
  init: true
  restart: unless-stopped
  stop_grace_period: 15s
  volumes:
    - clock:/var/lib/forklane-clock:ro

x-health: &health
  interval: 2s
  timeout: 3s
  retries: 15
  start_period: 5s

x-forklift: &forklift
  <<: *app
  stop_grace_period: 10s
  command:
    - forklane-forklift-start
    - --map=/usr/share/forklane/scenarios/paper-warehouse.json
    - --fleet=fleet-monitor:50054
    - --metrics_listen=0.0.0.0:9100
    - --motion=${FORKLANE_MOTION:-physical}
  depends_on:
    clock-init:
      condition: service_completed_successfully
    fleet-monitor:
      condition: service_healthy
  # Healthy once linked to the fleet monitor.
  healthcheck:
    <<: *health
    test: ["CMD", "forklane-http-check", "127.0.0.1", "9100", "/metrics", "^forklane_forklift_connected 1"]
  # Prometheus finds every forklift container by this alias.
  networks:
    default:
      aliases: [forklift]

x-forklift-env: &forklift-env
  FORKLANE_TIME_SCALE: ${FORKLANE_TIME_SCALE:-20}

services:
  # One-shot: the shared clock (deploy/bin/forklane-clock-init). Builds the
  # image every Forklane service runs.
  clock-init:
    image: forklane/forklane:local
    build:
      context: .
      dockerfile: deploy/Dockerfile
      target: runtime
      args:
        BASE_IMAGE: ${FORKLANE_BASE_IMAGE:-debian:bookworm-slim}
    command: [forklane-clock-init, "--time_scale=${FORKLANE_TIME_SCALE:-20}", "--epoch=${FORKLANE_CLOCK_EPOCH:-}"]
    volumes:
      - clock:/var/lib/forklane-clock
    restart: "no"

  routing:
    <<: *app
    # Routing keeps no clock: every request carries its warehouse time.
    command:
      - forklane-routing
      - --map=/usr/share/forklane/scenarios/paper-warehouse.json
      - --listen=0.0.0.0:50052
      - --metrics_listen=0.0.0.0:9102
      - --margin=5
    volumes: []
    healthcheck:
      <<: *health
      test: [CMD, forklanectl, health, --addr=127.0.0.1:50052, --service=forklane.routing.v1.Routing]

  allocation:
    <<: *app
    command:
      - forklane-allocation
      - --flagfile=/var/lib/forklane-clock/clock.flags
      - --time_scale=${FORKLANE_TIME_SCALE:-20}
      - --map=/usr/share/forklane/scenarios/paper-warehouse.json
      - --db=/var/lib/forklane/orders/orders.db
      - --listen=0.0.0.0:50053
      - --metrics_listen=0.0.0.0:9103
      - --routing=routing:50052
      - --fleet=fleet-monitor:50054
    # The only writer of the order database.
    volumes:
      - clock:/var/lib/forklane-clock:ro
      - orders:/var/lib/forklane/orders
    depends_on:
      clock-init:
        condition: service_completed_successfully
      routing:
        condition: service_healthy
    healthcheck:
      <<: *health
      test: [CMD, forklanectl, health, --addr=127.0.0.1:50053, --service=forklane.allocation.v1.TaskAllocation]

  fleet-monitor:
    <<: *app
    command:
      - forklane-fleet-monitor
      - --flagfile=/var/lib/forklane-clock/clock.flags
      - --time_scale=${FORKLANE_TIME_SCALE:-20}
      - --map=/usr/share/forklane/scenarios/paper-warehouse.json
      - --listen=0.0.0.0:50054
      - --metrics_listen=0.0.0.0:9104
      - --routing=routing:50052
      - --allocation=allocation:50053
    depends_on:
      clock-init:
        condition: service_completed_successfully
      routing:
        condition: service_healthy
      allocation:
        condition: service_healthy
    healthcheck:
      <<: *health
      test: [CMD, forklanectl, health, --addr=127.0.0.1:50054, --service=forklane.fleet.v1.FleetMonitor]

  # The public API, the one published application port.
  gateway:
    <<: *app
    command:
      - forklane-gateway
      - --flagfile=/var/lib/forklane-clock/clock.flags
      - --time_scale=${FORKLANE_TIME_SCALE:-20}
      - --listen=0.0.0.0:50051
      - --http_listen=0.0.0.0:8080
      - --metrics_listen=0.0.0.0:9101
      - --allocation=allocation:50053
      - --fleet=fleet-monitor:50054
      - --routing=routing:50052
    ports:
      - ${FORKLANE_HTTP_PORT:-127.0.0.1:8080}:8080
    depends_on:
      clock-init:
        condition: service_completed_successfully
      routing:
        condition: service_healthy
      allocation:
        condition: service_healthy
      fleet-monitor:
        condition: service_healthy
    healthcheck:
      <<: *health
      test: [CMD, forklanectl, health, --addr=127.0.0.1:50051, --service=forklane.gateway.v1.Gateway]

  # The forklifts of sim/scenarios/paper-orders.json: ids, start nodes and
  # headings as forklane-warehouse gives them. More: docs/deployment.md.
  forklift-f1:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F1, FORKLIFT_NODE: D1, FORKLIFT_HEADING: "0"}
  forklift-f2:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F2, FORKLIFT_NODE: D2, FORKLIFT_HEADING: "0"}
  forklift-f3:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F3, FORKLIFT_NODE: D3, FORKLIFT_HEADING: "0"}
  forklift-f4:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F4, FORKLIFT_NODE: D4, FORKLIFT_HEADING: "0"}
  forklift-f5:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F5, FORKLIFT_NODE: D5, FORKLIFT_HEADING: "0"}
  forklift-f6:
    <<: *forklift
    environment: {<<: *forklift-env, FORKLIFT_ID: F6, FORKLIFT_NODE: D6, FORKLIFT_HEADING: "0"}
  # A seventh, at the charger (the paper map's one free home node), only with
  # `--profile extra-forklift`. More need a map with more depots; each is one
  # more block like these (docs/deployment.md, "More forklifts").
  forklift-f7:
    <<: *forklift
    profiles: [extra-forklift]
    environment: {<<: *forklift-env, FORKLIFT_ID: F7, FORKLIFT_NODE: CH, FORKLIFT_HEADING: "0"}

  prometheus:
    image: forklane/prometheus:local
    build:
      context: .
      dockerfile: deploy/Dockerfile
      target: prometheus
      args:
        BASE_IMAGE: ${FORKLANE_BASE_IMAGE:-debian:bookworm-slim}
    init: true
    restart: unless-stopped
    stop_grace_period: 15s
    ports:
      - ${FORKLANE_PROMETHEUS_PORT:-127.0.0.1:9090}:9090
    volumes:
      - prometheus-data:/prometheus
    healthcheck:
      <<: *health
      test: ["CMD", "forklane-http-check", "127.0.0.1", "9090", "/-/ready"]

volumes:
  clock:
  orders:
  prometheus-data:
