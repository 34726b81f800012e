# Forklane: thin wrapper over CMake/ctest. See README.md.
BUILD    ?= build
JOBS     ?= 2
TYPE     ?= Release
MOVINGAI ?= $(abspath ../shared/benchmarks/movingai)
PLAN     := $(BUILD)/bin/forklane-plan

# Every Debian 12 package the build, the tests and the benchmarks need.
DEB_PACKAGES := build-essential cmake ninja-build pkgconf ccache git \
  libabsl-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev \
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto \
  libspdlog-dev prometheus-cpp-dev libcpp-httplib-dev libsqlite3-dev prometheus \
  golang-github-gogo-googleapis-dev libeigen3-dev python3 time hey

.PHONY: all deps build test bench scale-plan mission-bench run plan plan-modes clean help up down load

all: build

help:
	@echo "make deps    install the Debian packages the build needs (as root; idempotent)"
	@echo "make build   configure and build into $(BUILD)/ (binaries in $(BUILD)/bin)"
	@echo "make test    build and run every test (ctest)"
	@echo "make run     run the paper's whole warehouse (services + 6 forklifts) until Ctrl-C"
	@echo "make plan   plan the paper's scenario offline (forklane-plan) and draw it"
	@echo "make bench   run the planner benchmarks (MovingAI maps in $(MOVINGAI))"
	@echo "make scale-plan  generate warehouses of $(SCALE_SIZES) forklifts and plan each (about an hour)"
	@echo "make mission-bench  routing's time per mission in a busy $(MISSION_SIZES)-forklift warehouse (minutes)"
	@echo "make load    load test: $(FORKLIFTS) virtual forklifts for $(DURATION_S) s (docs/load-test.md)"
	@echo "make up      the paper's warehouse in containers (docker compose; docs/deployment.md)"
	@echo "make down    stop and remove those containers (their volumes stay)"

deps:
	@missing=$$(for p in $(DEB_PACKAGES); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed' || echo $$p; done); \
	if [ -z "$$missing" ]; then echo "deps: all packages installed"; else \
	  echo "deps: installing $$missing"; \
	  if [ "$$(id -u)" -ne 0 ]; then echo "deps: run as root (su -c 'make deps', or sudo make deps)"; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; fi

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(TYPE)

build: $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# The main job: the paper's whole warehouse as local processes (gateway REST on
# :8080, gRPC on :50051), its orders run to completion, then serving until Ctrl-C.
# RUN_FLAGS adds launcher flags, e.g. RUN_FLAGS="--time_scale 50 --exit_when_done".
RUN_FLAGS ?=
run: build
	$(BUILD)/bin/forklane-warehouse --map sim/scenarios/paper-warehouse.json \
	  --scenario sim/scenarios/paper-orders.json --out_dir $(BUILD)/run $(RUN_FLAGS)

# The offline planner on the same scenario: one plan, its JSON and its picture.
plan: build
	$(PLAN) --map sim/scenarios/paper-warehouse.json --tasks sim/scenarios/paper-orders.json \
	  --out $(BUILD)/paper-plan.json --svg $(BUILD)/paper-plan.svg
	@echo "plan: $(BUILD)/paper-plan.json  picture: $(BUILD)/paper-plan.svg"

# The paper's comparison (Fig. 10): the same orders under the three planners.
plan-modes: build
	-$(PLAN) --map sim/scenarios/paper-warehouse.json --tasks sim/scenarios/paper-orders.json --mode shortest --list_problems=false --svg $(BUILD)/paper-shortest.svg
	$(PLAN) --map sim/scenarios/paper-warehouse.json --tasks sim/scenarios/paper-orders.json --mode time-windows
	$(PLAN) --map sim/scenarios/paper-warehouse.json --tasks sim/scenarios/paper-orders.json --mode time-windows+maneuvers

bench: build
	python3 bench/run_bench.py --plan $(PLAN) --movingai $(MOVINGAI) --out $(BUILD)/bench
	$(BUILD)/bin/planner_microbench --benchmark_min_time=0.2
	$(BUILD)/bin/allocation_microbench --benchmark_min_time=0.2
	$(BUILD)/bin/assignment_microbench --benchmark_min_time=0.2
	$(BUILD)/bin/sim_vehicle_microbench --benchmark_min_time=0.2

# The generated warehouse (docs/generated-warehouse.md) at growing fleet sizes:
# each generated, then planned under /usr/bin/time -v; writes
# $(BUILD)/scale-plan/results.{md,json,svg}, the figures of docs/benchmarks.md.
# SCALE_SIZES=10,100 for a quick look.
SCALE_SIZES ?= 10,100,300,1000,2000
scale-plan: build
	python3 bench/scale_plan.py --plan $(PLAN) --sizes $(SCALE_SIZES) --out $(BUILD)/scale-plan

# Routing's planning time per mission as the routing service meets it: the
# generated warehouse of each of MISSION_SIZES forklifts, MISSIONS missions
# planned one after the other against those on their way, the whole mission
# at once and its legs in turn; writes $(BUILD)/mission-stream/results.{md,json,svg}
# (docs/benchmarks.md, "Planning a mission in a busy warehouse").
MISSION_SIZES ?= 1000
MISSIONS ?= 1500
mission-bench: build
	python3 bench/mission_stream.py --bench $(BUILD)/bin/mission_stream_bench --sizes $(MISSION_SIZES) \
	  --missions $(MISSIONS) --out $(BUILD)/mission-stream

# The load test (docs/load-test.md): a generated warehouse of FORKLIFTS
# forklifts, its services (forklane-warehouse --external_forklifts, free
# ports, time scale LOAD_TIME_SCALE), and forklane-load playing every
# forklift for DURATION_S wall seconds while it submits ORDERS_PER_S orders
# per second; writes $(BUILD)/load/report.{json,svg} and stops the warehouse.
# LOAD_FLAGS adds forklane-load flags (--burst 50 --block_arcs_per_min 2 ...);
# TARGET_FLAGS aims it at a running warehouse instead (make up: docs/load-test.md).
FORKLIFTS ?= 300
DURATION_S ?= 180
ORDERS_PER_S ?= 2
LOAD_TIME_SCALE ?= 10
LOAD_FLAGS ?=
TARGET_FLAGS ?=
load: build
	LOAD_TIME_SCALE=$(LOAD_TIME_SCALE) TARGET_FLAGS="$(TARGET_FLAGS)" tools/load/run_load.sh $(BUILD)/bin $(BUILD)/load \
	  $(FORKLIFTS) $(DURATION_S) --orders_per_s $(ORDERS_PER_S) $(LOAD_FLAGS)

clean:
	rm -rf $(BUILD)

# The warehouse in containers (docker-compose.yml, docs/deployment.md), with
# whichever of `docker compose` (v2) and `docker-compose` (1.29) exists.
COMPOSE = $(shell if docker compose version >/dev/null 2>&1; then echo "docker compose"; \
  elif command -v docker-compose >/dev/null 2>&1; then echo docker-compose; fi)
NO_COMPOSE := neither 'docker compose' nor 'docker-compose' found (apt-get install docker.io docker-compose)

BASE_IMAGE = $${FORKLANE_BASE_IMAGE:-debian:bookworm-slim}

# The base image is pulled where a registry answers, else made from Debian's
# archive (deploy/make-base-image.sh, as root, 2 to 3 minutes, once).
up:
	@test -n "$(COMPOSE)" || { echo "up: $(NO_COMPOSE)"; exit 1; }
	@docker info >/dev/null 2>&1 || { echo "up: no Docker engine answers (start it: systemctl start docker, or as root: dockerd &)"; exit 1; }
	@docker image inspect "$(BASE_IMAGE)" >/dev/null 2>&1 || timeout 60 docker pull -q "$(BASE_IMAGE)" >/dev/null 2>&1 || \
	  { echo "up: $(BASE_IMAGE) cannot be pulled: making it from Debian's archive (deploy/make-base-image.sh)"; \
	    deploy/make-base-image.sh --name "$(BASE_IMAGE)"; }
	$(COMPOSE) -p forklane up -d --build
	@echo "up: gateway REST on http://$${FORKLANE_HTTP_PORT:-127.0.0.1:8080}, Prometheus on http://$${FORKLANE_PROMETHEUS_PORT:-127.0.0.1:9090}"

down:
	@test -n "$(COMPOSE)" || { echo "down: $(NO_COMPOSE)"; exit 1; }
	$(COMPOSE) -p forklane down
