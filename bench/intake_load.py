#!/usr/bin/env python3
"""Order intake under load (docs/benchmarks.md, "Order intake").

Starts the paper warehouse (forklane-warehouse, ideal motion, every process on
this machine) on free loopback ports, submits orders through the gateway's
REST API with `hey` at a fixed rate for a fixed time (each POST a new order),
stops the warehouse with SIGTERM, and checks in its SQLite file that every
acknowledged order (HTTP 200) is there. Prints one JSON line.

  bench/intake_load.py --bin_dir build/bin [--rate 500] [--seconds 10] [--workers 50]
"""
import argparse
import json
import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url, limit_s):
    end = time.time() + limit_s
    while time.time() < end:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return json.loads(r.read() or b"{}")
        except Exception:  # not up yet
            pass
        time.sleep(0.5)
    raise SystemExit(f"intake_load: {url} did not answer within {limit_s} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin_dir", required=True)
    ap.add_argument("--rate", type=int, default=500, help="orders per second, in total")
    ap.add_argument("--seconds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=50)
    ap.add_argument("--out_dir", default="")
    args = ap.parse_args()
    out_dir = args.out_dir or tempfile.mkdtemp(prefix="intake-")
    os.makedirs(out_dir, exist_ok=True)
    http_port, grpc_port = free_port(), free_port()
    warehouse = subprocess.Popen(
        [os.path.join(args.bin_dir, "forklane-warehouse"), "--map", f"{ROOT}/sim/scenarios/paper-warehouse.json",
         "--scenario", f"{ROOT}/sim/scenarios/paper-orders.json", "--motion", "ideal", "--time_scale", "20",
         "--http_port", str(http_port), "--grpc_port", str(grpc_port), "--out_dir", out_dir,
         "--log_level", "warn", "--timeout", "600"],
        stdout=open(os.path.join(out_dir, "warehouse.out"), "w"), stderr=subprocess.STDOUT)
    try:
        base = f"http://127.0.0.1:{http_port}"
        wait_http(f"{base}/v1/map", 120)
        # The scenario's own orders are in before the load starts.
        end = time.time() + 60
        while time.time() < end and len(wait_http(f"{base}/v1/orders", 10).get("orders", [])) < 12:
            time.sleep(0.5)
        before = len(wait_http(f"{base}/v1/orders", 10).get("orders", []))
        hey = subprocess.run(
            ["hey", "-z", f"{args.seconds}s", "-c", str(args.workers), "-q", str(args.rate / args.workers),
             "-m", "POST", "-T", "application/json", "-d", '{"pickup_station":"A-01","dropoff_station":"dock-1"}',
             f"{base}/v1/orders"], capture_output=True, text=True, check=True).stdout
    finally:
        warehouse.send_signal(signal.SIGTERM)
        try:
            warehouse.wait(60)
        except subprocess.TimeoutExpired:
            warehouse.kill()
            warehouse.wait()
    statuses = {int(c): int(n) for c, n in re.findall(r"\[(\d{3})\]\s+(\d+) responses", hey)}
    def pct(p):
        m = re.search(rf"\s{p}% in ([0-9.]+) secs", hey)
        return round(float(m.group(1)) * 1000, 1) if m else None
    rps = float(re.search(r"Requests/sec:\s+([0-9.]+)", hey).group(1))
    with sqlite3.connect(os.path.join(out_dir, "orders.db")) as db:
        stored = db.execute("SELECT COUNT(*) FROM orders").fetchone()[0]
    acked = statuses.get(200, 0)
    sent = sum(statuses.values())
    result = {"rate": args.rate, "seconds": args.seconds, "workers": args.workers, "requests_per_s": rps,
              "p50_ms": pct(50), "p90_ms": pct(90), "p99_ms": pct(99), "statuses": statuses,
              "acknowledged": acked, "stored_after_stop": stored - before,
              "every_acknowledged_stored": stored - before >= acked and stored - before <= sent,
              "out_dir": out_dir}
    print(json.dumps(result))
    return 0 if result["every_acknowledged_stored"] else 1


if __name__ == "__main__":
    sys.exit(main())
