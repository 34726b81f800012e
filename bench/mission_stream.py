#!/usr/bin/env python3
"""Planning a mission in a busy warehouse (docs/benchmarks.md): for each
fleet size, generate the warehouse (sim/scenarios/generate_warehouse.py) and
run mission_stream_bench on it twice, the whole mission searched at once
(--legs_in_turn=false) and its legs in turn (routing's default). Prints one
row per run as it finishes and writes results.md (the table), results.json
(every run's figures and samples) and results.svg (planning time against the
forklifts already on their way, both searches) into --out.

usage: mission_stream.py --bench build/bin/mission_stream_bench --out build/mission-stream
                         [--sizes 1000] [--missions 1500] [--seed 1]

Exit status 0 when every run finished, 1 otherwise.
"""
import argparse
import datetime
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
GENERATOR = os.path.join(HERE, "..", "sim", "scenarios", "generate_warehouse.py")
sys.path.insert(0, HERE)
from scale_plan import machine  # noqa: E402  (the same machine line as make scale-plan)

SEARCHES = [("whole mission", False), ("legs in turn", True)]
COLORS = {False: "#c0392b", True: "#2471a3"}


def run(bench, warehouse, orders, missions, legs_in_turn, out_json):
    cmd = [bench, "--map", warehouse, "--tasks", orders, "--missions", str(missions),
           f"--legs_in_turn={'true' if legs_in_turn else 'false'}", "--out", out_json]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"mission_stream: {' '.join(cmd)}: exit {p.returncode}: {p.stderr.strip()}")
    with open(out_json) as f:
        return json.load(f)


def row(r, name):
    return (f"| {r['forklifts']:,} | {name} | {r['missions']:,} | {r['busy_max']:,} | "
            f"{r['plan_ms_p50']:.1f} / {r['plan_ms_p90']:.1f} / {r['plan_ms_p99']:.1f} / {r['plan_ms_max']:.1f} | "
            f"{r['plan_ms_mean']:.1f} | {r['expansions_p50']:,.0f} / {r['expansions_p99']:,.0f} | "
            f"{r['mission_s_mean']:,.0f} / {r['mission_s_p99']:,.0f} |")


def svg(runs):
    """Planning time (ms, per mission) against the forklifts on their way."""
    left, right, top, bottom = 70, 690, 40, 360
    busy_hi = max(max(s[4] for s in r["samples"]) for r, _ in runs)
    busy_hi = max(100, -(-busy_hi // 100) * 100)  # up to a round hundred
    ms_hi = max(max(s[1] for s in r["samples"]) for r, _ in runs) or 1.0

    def x(b):
        return left + (right - left) * b / busy_hi

    def y(ms):
        return bottom - (bottom - top) * min(ms, ms_hi) / ms_hi

    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="760" height="420" font-family="sans-serif" '
           'font-size="12">',
           '<rect width="760" height="420" fill="white"/>',
           f'<text x="{left}" y="22" font-size="14">Planning one mission against the forklifts on their way '
           f'({runs[0][0]["forklifts"]:,} forklifts)</text>',
           f'<line x1="{left}" y1="{bottom}" x2="{right}" y2="{bottom}" stroke="black"/>',
           f'<line x1="{left}" y1="{top}" x2="{left}" y2="{bottom}" stroke="black"/>']
    for k in range(6):
        ms = ms_hi * k / 5
        out.append(f'<text x="{left - 6}" y="{y(ms) + 4:.1f}" text-anchor="end">{ms:.0f}</text>')
        out.append(f'<line x1="{left}" y1="{y(ms):.1f}" x2="{right}" y2="{y(ms):.1f}" stroke="#eee"/>')
        b = busy_hi * k / 5
        out.append(f'<text x="{x(b):.1f}" y="{bottom + 16}" text-anchor="middle">{b:.0f}</text>')
    out.append(f'<text x="{(left + right) / 2}" y="{bottom + 36}" text-anchor="middle">forklifts on their way '
               'when the mission was planned</text>')
    out.append(f'<text x="18" y="{(top + bottom) / 2}" transform="rotate(-90 18 {(top + bottom) / 2})" '
               'text-anchor="middle">wall ms per mission</text>')
    for i, (r, in_turn) in enumerate(runs):
        color = COLORS[in_turn]
        every = max(1, len(r["samples"]) // 750)  # at most about 750 points a run: a small file
        for s in r["samples"][::every]:
            out.append(f'<circle cx="{x(s[4]):.1f}" cy="{y(s[1]):.1f}" r="1.6" fill="{color}" '
                       'fill-opacity="0.5"/>')
        name = dict((v, n) for n, v in SEARCHES)[in_turn]
        out.append(f'<circle cx="{left + 20}" cy="{top + 12 + 18 * i}" r="4" fill="{color}"/>')
        out.append(f'<text x="{left + 30}" y="{top + 16 + 18 * i}">{name}: p50 {r["plan_ms_p50"]:.0f} ms, '
                   f'p99 {r["plan_ms_p99"]:.0f} ms, missions {r["mission_s_mean"]:,.0f} s on average</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", required=True, help="the mission_stream_bench binary")
    ap.add_argument("--out", required=True, help="directory for the warehouses and results")
    ap.add_argument("--sizes", default="1000", help="fleet sizes, comma-separated")
    ap.add_argument("--missions", type=int, default=1500, help="missions planned per run")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    try:
        sizes = [int(s) for s in args.sizes.split(",")]
    except ValueError:
        sys.exit(f"mission_stream: --sizes '{args.sizes}': expected numbers separated by commas")
    if args.missions <= 0:
        sys.exit("mission_stream: --missions must be > 0")
    os.makedirs(args.out, exist_ok=True)
    table = ["| forklifts | search | missions | on their way, at most | plan ms p50 / p90 / p99 / max | "
             "mean ms | expansions p50 / p99 | mission s mean / p99 |",
             "|---|---|---|---|---|---|---|---|"]
    results = []
    last = []
    for n in sizes:
        subprocess.run([sys.executable, GENERATOR, "--forklifts", str(n), "--seed", str(args.seed), "--out",
                        args.out], check=True, capture_output=True)
        warehouse = os.path.join(args.out, f"warehouse-n{n}-s{args.seed}.json")
        orders = os.path.join(args.out, f"orders-n{n}-s{args.seed}.json")
        last = []
        for name, in_turn in SEARCHES:
            r = run(args.bench, warehouse, orders, args.missions, in_turn,
                    os.path.join(args.out, f"run-n{n}-{'turn' if in_turn else 'whole'}.json"))
            table.append(row(r, name))
            print(table[-1], flush=True)
            results.append(r)
            last.append((r, in_turn))
    stamp = f"{datetime.date.today().isoformat()}, {machine()}"
    with open(os.path.join(args.out, "results.md"), "w") as f:
        f.write("\n".join(table) + f"\n\n({stamp})\n")
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"machine": stamp, "runs": results}, f)
    with open(os.path.join(args.out, "results.svg"), "w") as f:
        f.write(svg(last))
    return 0


if __name__ == "__main__":
    sys.exit(main())
