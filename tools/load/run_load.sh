#!/bin/sh
# make load: a generated warehouse, its services started by
# `forklane-warehouse --external_forklifts` on free loopback ports, and
# forklane-load playing its forklifts against them (docs/load-test.md).
# The warehouse is stopped at the end, also when something fails.
#
#   tools/load/run_load.sh BIN_DIR OUT_DIR FORKLIFTS DURATION_S [forklane-load flags...]
#
# Environment: LOAD_SEED (1), LOAD_TIME_SCALE (10), LOAD_MARGIN (5),
# LOAD_ORDERS_PER_FORKLIFT (2), LOAD_LOG_LEVEL (warn: the services' logs). With TARGET_FLAGS set, no warehouse is
# started: forklane-load is aimed at the one those flags name (make up).
set -eu
bin=$1 out=$2 forklifts=$3 duration=$4
shift 4
seed=${LOAD_SEED:-1}
scale=${LOAD_TIME_SCALE:-10}
margin=${LOAD_MARGIN:-5}
mkdir -p "$out"
if [ -n "${TARGET_FLAGS:-}" ]; then
  # shellcheck disable=SC2086
  exec "$bin/forklane-load" $TARGET_FLAGS --duration_s "$duration" --report "$out/report.json" "$@"
fi
python3 sim/scenarios/generate_warehouse.py --forklifts "$forklifts" --seed "$seed" --out "$out/scenario" \
  --orders_per_forklift "${LOAD_ORDERS_PER_FORKLIFT:-2}" >"$out/generate.log"
map="$out/scenario/warehouse-n$forklifts-s$seed.json"
orders="$out/scenario/orders-n$forklifts-s$seed.json"
# Two free ports for the gateway (the launcher picks the other services' ports).
ports=$(python3 -c 'import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*(x.getsockname()[1] for x in s))')
http_port=${ports% *} grpc_port=${ports#* }
rm -f "$out/run/warehouse.json"
"$bin/forklane-warehouse" --map "$map" --scenario "$orders" --external_forklifts --out_dir "$out/run" \
  --http_port "$http_port" --grpc_port "$grpc_port" --time_scale "$scale" --margin "$margin" --motion ideal \
  --startup_timeout 120 --log_level "${LOAD_LOG_LEVEL:-warn}" >"$out/warehouse.log" 2>&1 &
warehouse=$!
stop() {
  kill -TERM "$warehouse" 2>/dev/null || true
  wait "$warehouse" 2>/dev/null || true
}
trap stop EXIT
trap 'exit 130' INT TERM
i=0
until [ -f "$out/run/warehouse.json" ]; do
  if ! kill -0 "$warehouse" 2>/dev/null; then
    echo "load: forklane-warehouse ended before it served; the end of $out/warehouse.log:" >&2
    tail -n 20 "$out/warehouse.log" >&2
    exit 1
  fi
  i=$((i + 1))
  if [ "$i" -gt 1200 ]; then echo "load: the warehouse did not start within 120 s ($out/warehouse.log)" >&2; exit 1; fi
  sleep 0.1
done
status=0
"$bin/forklane-load" --warehouse "$out/run/warehouse.json" --duration_s "$duration" --margin "$margin" \
  --report "$out/report.json" "$@" || status=$?
echo "load: services' logs in $out/run/logs/, the launcher's in $out/warehouse.log" >&2
exit $status
