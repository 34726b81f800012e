#!/usr/bin/env bash
# End-to-end test of the Docker Compose warehouse (docker-compose.yml,
# docs/deployment.md), run by .ci/run as root on a fresh Debian 12:
#   1. installs docker.io, docker-compose and debootstrap if missing, starts
#      dockerd if no engine answers, builds the base image if absent
#      (deploy/make-base-image.sh) and the images (deploy/Dockerfile);
#   2. `compose up`, and waits until every container is healthy;
#   3. submits the paper scenario's 12 orders over REST to the published
#      gateway port and waits until all are done;
#   4. asserts through Prometheus's HTTP API that every target (4 services,
#      6 forklifts) is up and that the completed-orders counter is 12;
#   5. once the fleet is parked, submits the orders again, kills the container
#      of the first forklift to drive one of them, mid-route, waits until the
#      fleet monitor lists its wreck, tows wrecks away as an operator does, and
#      asserts that its order is queued again, done by another forklift, and
#      counted (reassignments >= 1, completed 24);
#   6. crashes another forklift (SIGKILL of its main process, which Docker's
#      restart policy answers) and asserts that the monitor raised an alert for
#      its lost link and that, restarted, it is back in service with no wreck;
#   7. `compose down -v`, also when a step fails, and stops the dockerd it
#      started, if it started one.
# It prints the time of every step. With no Docker engine it fails loudly,
# unless FORKLANE_SKIP_DOCKER=1.
set -euo pipefail

readonly PROGRAM="compose_test"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
readonly ROOT
readonly CLIENT="$ROOT/tests/e2e/e2e_client.py"
readonly SCENARIO="$ROOT/sim/scenarios/paper-orders.json"
readonly APP_IMAGE="forklane/forklane:local"
readonly PROMETHEUS_IMAGE="forklane/prometheus:local"
PROJECT="${FORKLANE_E2E_PROJECT:-forklane-e2e}"
SCALE="${FORKLANE_E2E_TIME_SCALE:-20}"
BASE_IMAGE="${FORKLANE_BASE_IMAGE:-debian:bookworm-slim}"
COMPOSE_CHOICE="${FORKLANE_COMPOSE:-}"
KEEP_LOGS=0

usage() {
  cat <<EOF
usage: tests/e2e/compose_test.sh [--compose 'docker compose'|docker-compose] [--keep-logs]

The end-to-end test of the Docker Compose warehouse (see the top of this file
and docs/deployment.md). Run as root (it may install packages and start
dockerd). Environment:
  FORKLANE_SKIP_DOCKER=1        skip this test (loudly) instead of running it;
                                without it, a machine where no Docker engine
                                can be started fails the test
  FORKLANE_COMPOSE              the compose command (default: 'docker compose'
                                if it works, else docker-compose)
  FORKLANE_E2E_TIME_SCALE       warehouse seconds per wall second (default 20,
                                as make run; the fleet monitor's silence
                                timeout is never below 2 wall seconds)
  FORKLANE_E2E_PROJECT          compose project name (default forklane-e2e)
  FORKLANE_BASE_IMAGE           base image (default debian:bookworm-slim; made
                                with deploy/make-base-image.sh when absent)
  --keep-logs                   keep the log directory even when all passed
EOF
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --compose) [[ $# -ge 2 ]] || { echo "$PROGRAM: --compose needs a value" >&2; exit 1; }
      COMPOSE_CHOICE="$2"; shift 2 ;;
    --keep-logs) KEEP_LOGS=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "$PROGRAM: unknown argument '$1' (see --help)" >&2; exit 1 ;;
  esac
done

banner() {
  echo "$PROGRAM: ************************************************************"
  local line
  for line in "$@"; do echo "$PROGRAM: *** $line"; done
  echo "$PROGRAM: ************************************************************"
}

if [[ ${FORKLANE_SKIP_DOCKER:-0} == 1 ]]; then
  banner "SKIPPED: FORKLANE_SKIP_DOCKER=1, the Docker Compose warehouse was NOT tested"
  exit 0
fi

LOGS="$(mktemp -d "${TMPDIR:-/tmp}/forklane-e2e.XXXXXX")"
PASSED=0
STARTED=0
TIMINGS=()
STEP_NAME=""
STEP_START=0
SECONDS=0

say() { echo "$PROGRAM: [$(printf '%4d' "$SECONDS")s] $*"; }

step() {
  end_step
  STEP_NAME="$1"
  STEP_START=$SECONDS
  say "== $STEP_NAME"
}

end_step() {
  if [[ -n $STEP_NAME ]]; then
    TIMINGS+=("$(printf '%-40s %5ds' "$STEP_NAME" $((SECONDS - STEP_START)))")
    STEP_NAME=""
  fi
}

print_timings() {
  end_step
  echo "$PROGRAM: timings:"
  local line
  for line in "${TIMINGS[@]}"; do echo "$PROGRAM:   $line"; done
  echo "$PROGRAM:   $(printf '%-40s %5ds' total "$SECONDS")"
}

pass() {
  PASSED=$((PASSED + 1))
  say "ok: $*"
}

# Fails the test: the reason, the end of a log if given, the timings.
fail() {
  local why="$1" log="${2:-}"
  if [[ -n $log && -f $log ]]; then
    echo "$PROGRAM: the end of $log:" >&2
    tail -n 30 "$log" | sed 's/^/    /' >&2
  fi
  banner "FAILED: $why" "logs: $LOGS"
  print_timings
  echo "$PROGRAM: $PASSED passed, 1 failed"
  exit 1
}

# Runs a command with its output in $LOGS/<name>.log; on failure, fails the
# test with `why` and the end of that log.
logged() {
  local name="$1" why="$2"
  shift 2
  "$@" >"$LOGS/$name.log" 2>&1 || fail "$why" "$LOGS/$name.log"
}

install_packages() {
  [[ $(id -u) -eq 0 ]] || fail "$* missing and not root: install them (apt-get install $*) or run as root"
  say "installing $*"
  logged apt "apt-get install $* failed" \
    bash -c "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $*"
}

# The dockerd this test started, if any: stopped on every exit, so that no
# engine outlives the test that needed it.
DOCKERD_PID=""
stop_dockerd() {
  [[ -n $DOCKERD_PID ]] || return 0
  kill "$DOCKERD_PID" 2>/dev/null || true
  local _
  for _ in $(seq 40); do
    kill -0 "$DOCKERD_PID" 2>/dev/null || break
    sleep 0.5
  done
  if kill -0 "$DOCKERD_PID" 2>/dev/null; then kill -9 "$DOCKERD_PID" 2>/dev/null || true; fi
  echo "$PROGRAM: stopped the dockerd it started (pid $DOCKERD_PID)"
  DOCKERD_PID=""
}
trap stop_dockerd EXIT

# --- 1. tools, engine, images ------------------------------------------------
step "tools"
missing=()
command -v docker >/dev/null || missing+=(docker.io)
command -v dockerd >/dev/null || [[ " ${missing[*]} " == *" docker.io "* ]] || missing+=(docker.io)
docker compose version >/dev/null 2>&1 || command -v docker-compose >/dev/null || missing+=(docker-compose)
command -v python3 >/dev/null || missing+=(python3)
if [[ ${#missing[@]} -gt 0 ]]; then install_packages "${missing[@]}"; fi
if [[ -n $COMPOSE_CHOICE ]]; then
  read -r -a COMPOSE <<<"$COMPOSE_CHOICE"
elif docker compose version >/dev/null 2>&1; then
  COMPOSE=(docker compose)
else
  COMPOSE=(docker-compose)
fi
"${COMPOSE[@]}" version >/dev/null 2>&1 || fail "'${COMPOSE[*]}' does not run"
say "compose command: ${COMPOSE[*]} ($("${COMPOSE[@]}" version 2>/dev/null | head -n 1))"

step "docker engine"
if ! docker info >/dev/null 2>&1; then
  if command -v dockerd >/dev/null && [[ $(id -u) -eq 0 ]]; then
    say "no engine answers: starting dockerd (log: /var/log/forklane-e2e-dockerd.log)"
    setsid dockerd >/var/log/forklane-e2e-dockerd.log 2>&1 </dev/null &
    DOCKERD_PID=$!
    for _ in $(seq 60); do
      docker info >/dev/null 2>&1 && break
      sleep 0.5
    done
  fi
  if ! docker info >/dev/null 2>&1; then
    tail -n 20 /var/log/forklane-e2e-dockerd.log 2>/dev/null | sed 's/^/    /' >&2 || true
    banner "NO DOCKER ENGINE could be started on this machine: the Docker Compose" \
      "warehouse was NOT tested. Set FORKLANE_SKIP_DOCKER=1 to skip this test."
    print_timings
    echo "$PROGRAM: $PASSED passed, 1 failed"
    exit 1
  fi
fi
say "engine: Docker $(docker version -f '{{.Server.Version}}' 2>/dev/null)"
pass "a Docker engine answers"

step "base image"
if docker image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
  say "$BASE_IMAGE exists"
else
  command -v debootstrap >/dev/null || install_packages debootstrap
  logged base-image "deploy/make-base-image.sh failed" "$ROOT/deploy/make-base-image.sh" --name "$BASE_IMAGE"
  say "$(tail -n 1 "$LOGS/base-image.log")"
fi

# One snapshot of the sources for the three builds, so that they build the
# same tree even while it is being edited (the runtime build then finds the
# builder stage in the cache instead of compiling again).
CONTEXT="$LOGS/context"
mkdir "$CONTEXT"
tar -C "$ROOT" --exclude=./.git --exclude='./build*' --exclude=./out -cf - . | tar -C "$CONTEXT" -xf -
build() {
  local name="$1"
  shift
  logged "build-$name" "docker build of $name failed" \
    docker build -f "$CONTEXT/deploy/Dockerfile" --build-arg BASE_IMAGE="$BASE_IMAGE" "$@" "$CONTEXT"
}
step "image prometheus"
build prometheus --target prometheus -t "$PROMETHEUS_IMAGE"
step "image builder (dev packages, compile)"
build builder --target builder -t forklane/builder:local
step "image runtime"
build runtime --target runtime -t "$APP_IMAGE"
# The images these builds replaced (never a tagged one, never another project's).
docker image prune -f --filter label=org.forklane.project=forklane >/dev/null
say "$APP_IMAGE $(docker image inspect -f '{{.Size}}' "$APP_IMAGE" | awk '{printf "%.0f MB", $1 / 1e6}')," \
  "$PROMETHEUS_IMAGE $(docker image inspect -f '{{.Size}}' "$PROMETHEUS_IMAGE" | awk '{printf "%.0f MB", $1 / 1e6}')"
logged promtool "promtool check config failed in $PROMETHEUS_IMAGE" \
  docker run --rm --entrypoint promtool "$PROMETHEUS_IMAGE" check config /etc/forklane/prometheus.yml
pass "promtool check config deploy/prometheus/prometheus.yml"

# --- 2. compose up -------------------------------------------------------------
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
HTTP_PORT="$(free_port)"
PROMETHEUS_PORT="$(free_port)"
[[ $HTTP_PORT != "$PROMETHEUS_PORT" ]] || PROMETHEUS_PORT="$(free_port)"
export FORKLANE_TIME_SCALE="$SCALE" FORKLANE_BASE_IMAGE="$BASE_IMAGE"
export FORKLANE_HTTP_PORT="127.0.0.1:$HTTP_PORT" FORKLANE_PROMETHEUS_PORT="127.0.0.1:$PROMETHEUS_PORT"
unset FORKLANE_CLOCK_EPOCH FORKLANE_MOTION
GATEWAY="http://127.0.0.1:$HTTP_PORT"
PROMETHEUS="http://127.0.0.1:$PROMETHEUS_PORT"
compose() { "${COMPOSE[@]}" -p "$PROJECT" -f "$ROOT/docker-compose.yml" "$@"; }

cleanup() {
  local status=$?
  trap - EXIT
  if [[ $STARTED -eq 1 ]]; then
    if [[ $status -ne 0 ]]; then compose logs --no-color >"$LOGS/compose.log" 2>&1 || true; fi
    local down_start=$SECONDS
    if compose down -v --remove-orphans >"$LOGS/down.log" 2>&1; then
      echo "$PROGRAM: compose down -v in $((SECONDS - down_start))s"
    else
      echo "$PROGRAM: compose down -v FAILED (see $LOGS/down.log)" >&2
      status=1
    fi
    local left
    left="$(docker ps -aq --filter "label=com.docker.compose.project=$PROJECT")"
    if [[ -n $left ]]; then
      echo "$PROGRAM: containers left after down: $left" >&2
      status=1
    fi
  fi
  if [[ $status -eq 0 && $KEEP_LOGS -eq 0 ]]; then rm -rf "$LOGS"; fi
  stop_dockerd
  exit "$status"
}
trap cleanup EXIT

step "compose up"
logged config "'${COMPOSE[*]} config' rejects docker-compose.yml" compose config -q
pass "${COMPOSE[*]} accepts docker-compose.yml"
compose down -v --remove-orphans >"$LOGS/down-before.log" 2>&1 || true  # a run killed half-way
STARTED=1
logged up "compose up failed" compose up -d --no-build

step "all containers healthy"
# Every container of the project: clock-init exited 0, the others healthy.
all_healthy() {
  local id report="" ok=1 name status health code
  for id in $(docker ps -aq --filter "label=com.docker.compose.project=$PROJECT"); do
    read -r name status health code < <(docker inspect -f \
      '{{index .Config.Labels "com.docker.compose.service"}} {{.State.Status}} {{if .State.Health}}{{.State.Health.Status}}{{else}}-{{end}} {{.State.ExitCode}}' "$id")
    report+=" $name=$status/$health"
    if [[ $name == clock-init ]]; then
      [[ $status == exited && $code == 0 ]] || ok=0
    elif [[ $status != running || $health != healthy ]]; then
      ok=0
    fi
  done
  HEALTH_REPORT="$report"
  [[ $ok -eq 1 && $(wc -w <<<"$report") -eq 12 ]]
}
deadline=$((SECONDS + 180))
until all_healthy; do
  [[ $SECONDS -lt $deadline ]] || fail "not every container healthy within 180 s:$HEALTH_REPORT"
  sleep 1
done
pass "12 containers up, 11 healthy and clock-init done:$HEALTH_REPORT"
logged parked-0 "the fleet monitor does not list the 6 forklifts idle at home" \
  python3 "$CLIENT" wait-parked --gateway "$GATEWAY" --scenario "$SCENARIO" --timeout 30
pass "the fleet monitor lists $(cat "$LOGS/parked-0.log")"

# --- 3. the paper's orders -----------------------------------------------------
step "paper orders (12) done"
logged submit-1 "submitting the paper orders failed" \
  python3 "$CLIENT" submit --gateway "$GATEWAY" --scenario "$SCENARIO" --prefix paper-orders --ids-file "$LOGS/ids-1"
say "$(cat "$LOGS/submit-1.log")"
logged wait-1 "the paper orders were not all done" \
  python3 "$CLIENT" wait-done --gateway "$GATEWAY" --ids-file "$LOGS/ids-1" --timeout 300
pass "12 orders submitted over REST to $GATEWAY and done ($(tail -n 1 "$LOGS/wait-1.log" | sed 's/^ *//'))"

# --- 4. Prometheus ---------------------------------------------------------------
step "prometheus targets and metric"
logged targets "Prometheus targets not all up" \
  python3 "$CLIENT" targets --prometheus "$PROMETHEUS" --expect 10
pass "$(cat "$LOGS/targets.log")"
logged completed-1 "the completed-orders counter does not equal the 12 submitted" \
  python3 "$CLIENT" query --prometheus "$PROMETHEUS" --expr 'sum(forklane_allocation_orders_completed_total)' --equals 12
pass "$(cat "$LOGS/completed-1.log")"

# --- 5. a forklift killed mid-route ------------------------------------------------
step "forklift killed, its order reassigned"
# As at the start of a run: the victim is then killed near its depot, not on
# a dock where its wreck would close the dock to every other forklift.
logged parked "the fleet did not park at home after the paper orders" \
  python3 "$CLIENT" wait-parked --gateway "$GATEWAY" --scenario "$SCENARIO"
logged submit-2 "submitting the second round of orders failed" \
  python3 "$CLIENT" submit --gateway "$GATEWAY" --scenario "$SCENARIO" --prefix e2e-round-2 --ids-file "$LOGS/ids-2"
# The forklifts' containers, looked up now: a compose command takes a second
# or more to start, tens of warehouse seconds at this time scale.
declare -A forklift_container
for id in F1 F2 F3 F4 F5 F6; do
  service="forklift-${id,,}"
  forklift_container[$id]="$(docker ps -q --filter "label=com.docker.compose.project=$PROJECT" \
    --filter "label=com.docker.compose.service=$service")"
  [[ -n ${forklift_container[$id]} ]] || fail "no running container for service $service"
done
logged in-progress "no order of the second round went in progress" \
  python3 "$CLIENT" wait-in-progress --gateway "$GATEWAY" --ids-file "$LOGS/ids-2"
read -r victim_order victim < "$LOGS/in-progress.log"
container="${forklift_container[$victim]:-}"
[[ -n $container ]] || fail "order $victim_order is driven by '$victim', not a forklift of the scenario"
# About 10 warehouse seconds down the road (as tests/integration does), near
# its depot: a wreck at a station would close it to every other forklift.
sleep "$(awk -v s="$SCALE" 'BEGIN { printf "%.2f", 10 / s }')"
docker kill "$container" >/dev/null
service="forklift-${victim,,}"
say "killed $service ($victim, driving order $victim_order)"
logged wreck "the fleet monitor did not take the killed forklift out of service" \
  python3 "$CLIENT" wait-wreck --gateway "$GATEWAY" --victim "$victim"
pass "$(cat "$LOGS/wreck.log"): the fleet monitor took it out of service"
# Orders that can only be served through a wreck wait until an operator tows
# it away (docs/faults.md); as tests/integration does, 2 s after it is listed.
logged wait-2 "the second round of orders was not all done after the kill" \
  python3 "$CLIENT" wait-done --gateway "$GATEWAY" --ids-file "$LOGS/ids-2" --timeout 300 --tow-wrecks-after 2
grep 'towed' "$LOGS/wait-2.log" | while read -r line; do say "$line"; done
pass "the 12 orders of the second round done after the kill"
logged reassigned "the killed forklift's order was not reassigned" \
  python3 "$CLIENT" check-reassigned --gateway "$GATEWAY" --order "$victim_order" --victim "$victim"
pass "$(cat "$LOGS/reassigned.log")"
[[ $(docker inspect -f '{{.State.Running}}' "$container") == false ]] ||
  fail "the killed container $service runs again"
logged reassignments "allocation counted no reassignment" \
  python3 "$CLIENT" query --prometheus "$PROMETHEUS" --expr 'sum(forklane_allocation_reassignments_total)' --at-least 1
pass "$(cat "$LOGS/reassignments.log")"
logged completed-2 "the completed-orders counter does not equal the 24 submitted" \
  python3 "$CLIENT" query --prometheus "$PROMETHEUS" --expr 'sum(forklane_allocation_orders_completed_total)' --equals 24
pass "$(cat "$LOGS/completed-2.log")"

# --- 6. a forklift crashed: restarted, back in service --------------------------
step "forklift crashed, restarted, back in service"
# Not `docker kill` (a container stopped by hand stays down): its main process
# killed from the host, as a crash, which the restart policy answers.
crashed=""
for id in F1 F2 F3 F4 F5 F6; do
  [[ $id != "$victim" ]] && { crashed="$id"; break; }
done
crash_container="${forklift_container[$crashed]}"
logged idle-3 "forklift $crashed is not idle after the second round" \
  python3 "$CLIENT" wait-back --gateway "$GATEWAY" --forklift "$crashed" --timeout 120
logged alerts-before "the fleet monitor's alert counter cannot be read" \
  python3 "$CLIENT" query --prometheus "$PROMETHEUS" --expr 'sum(forklane_fleet_alerts_total)' --at-least 0
alerts_before="$(sed 's/.*= //' "$LOGS/alerts-before.log")"
restarts_before="$(docker inspect -f '{{.RestartCount}}' "$crash_container")"
kill -9 "$(docker inspect -f '{{.State.Pid}}' "$crash_container")"
say "crashed forklift-${crashed,,} ($crashed): its main process killed with SIGKILL"
deadline=$((SECONDS + 60))
until [[ $(docker inspect -f '{{.RestartCount}}' "$crash_container") -gt $restarts_before &&
  $(docker inspect -f '{{.State.Running}}' "$crash_container") == true ]]; do
  [[ $SECONDS -lt $deadline ]] || fail "forklift-${crashed,,} was not restarted within 60 s (restart: unless-stopped)"
  sleep 0.5
done
pass "forklift-${crashed,,} restarted by Docker (restart count $(docker inspect -f '{{.RestartCount}}' "$crash_container"))"
logged crash-alert "the fleet monitor raised no alert for the crashed forklift's lost link" \
  python3 "$CLIENT" query --prometheus "$PROMETHEUS" --expr 'sum(forklane_fleet_alerts_total)' \
  --at-least "$((alerts_before + 1))"
logged back "the restarted forklift did not come back into service" \
  python3 "$CLIENT" wait-back --gateway "$GATEWAY" --forklift "$crashed"
pass "$(cat "$LOGS/back.log") (alerts: $(sed 's/.*= //' "$LOGS/crash-alert.log"))"

# --- 7. down ---------------------------------------------------------------------
step "compose down -v"
logged down "compose down -v failed" compose down -v --remove-orphans
STARTED=0
[[ -z $(docker ps -aq --filter "label=com.docker.compose.project=$PROJECT") ]] ||
  fail "containers of $PROJECT left after compose down"
[[ -z $(docker volume ls -q --filter "label=com.docker.compose.project=$PROJECT") ]] ||
  fail "volumes of $PROJECT left after compose down -v"
pass "compose down -v left no container and no volume"

print_timings
echo "$PROGRAM: $PASSED passed, 0 failed"
