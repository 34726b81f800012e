#!/usr/bin/env python3
"""Planner benchmark: forklane-plan on the MovingAI warehouse maps with growing
agent counts, and on the paper scenario. Prints one row per case (agents
planned, planning seconds, sum of costs, lower bound and ratio, makespan, peak
memory), writes them as Markdown and JSON, and draws them as an SVG chart.

usage: run_bench.py --plan build/bin/forklane-plan --movingai DIR --out DIR
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

SUMMARY = re.compile(r"(\w+)=([^\s]+)")


def run_case(plan, args, time_limit):
    cmd = ["/usr/bin/time", "-f", "peak_kb=%M", plan, "--progress=false",
           "--list_problems=false", "--time_limit", str(time_limit)] + args
    proc = subprocess.run(cmd, capture_output=True, text=True)
    fields = dict(SUMMARY.findall(proc.stdout))
    peak = re.search(r"peak_kb=(\d+)", proc.stderr)
    if not fields:
        raise RuntimeError(f"{' '.join(cmd)} printed no summary (exit {proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    fields["peak_mb"] = f"{int(peak.group(1)) / 1024:.0f}" if peak else "?"
    fields["exit"] = str(proc.returncode)
    return fields


def scen_agents(path):
    with open(path) as f:
        return sum(1 for line in f if line.strip() and not line.startswith("version"))


def svg_chart(rows, path):
    """Two panels: sum-of-costs ratio and planning seconds against agents."""
    series = {}
    for r in rows:
        if r["map"].startswith("warehouse-"):
            series.setdefault(r["map"], []).append(r)
    colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]
    w, h, pad = 460, 300, 50
    max_agents = max((int(r["agents"]) for r in rows if r["map"] in series), default=1)
    max_sec = max((float(r["planning_seconds"]) for r in rows if r["map"] in series), default=1)
    max_ratio = max([1.35] + [float(r["ratio"]) for r in rows if r["map"] in series])
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * w + 20}" height="{h + 90}" '
           'font-family="sans-serif" font-size="11">',
           '<rect width="100%" height="100%" fill="white"/>']

    def panel(x0, title, key, ymin, ymax, ref=None):
        out.append(f'<text x="{x0 + w / 2}" y="18" text-anchor="middle" font-size="13">{title}</text>')
        out.append(f'<rect x="{x0 + pad}" y="30" width="{w - pad - 10}" height="{h - 60}" '
                   'fill="none" stroke="#999"/>')
        def px(a): return x0 + pad + (w - pad - 10) * a / max_agents
        def py(v): return 30 + (h - 60) * (1 - (v - ymin) / (ymax - ymin))
        for i in range(5):
            v = ymin + (ymax - ymin) * i / 4
            out.append(f'<text x="{x0 + pad - 4}" y="{py(v) + 4}" text-anchor="end">{v:.2f}</text>')
        for a in range(0, max_agents + 1, max(100, max_agents // 5 // 100 * 100)):
            out.append(f'<text x="{px(a)}" y="{h - 14}" text-anchor="middle">{a}</text>')
        out.append(f'<text x="{x0 + w / 2}" y="{h + 2}" text-anchor="middle">agents</text>')
        if ref is not None:
            out.append(f'<line x1="{px(0)}" x2="{px(max_agents)}" y1="{py(ref[0])}" y2="{py(ref[0])}" '
                       f'stroke="#888" stroke-dasharray="4 3"/><text x="{px(0) + 4}" y="{py(ref[0]) - 3}" '
                       f'fill="#666">{ref[1]}</text>')
        for i, (name, pts) in enumerate(sorted(series.items())):
            c = colors[i % len(colors)]
            coords = " ".join(f"{px(int(p['agents'])):.1f},{py(float(p[key])):.1f}" for p in pts)
            out.append(f'<polyline points="{coords}" fill="none" stroke="{c}" stroke-width="2"/>')
            for p in pts:
                out.append(f'<circle cx="{px(int(p["agents"])):.1f}" cy="{py(float(p[key])):.1f}" r="3" '
                           f'fill="{c}"><title>{name} {p["agents"]} agents: {p[key]}</title></circle>')
    panel(0, "sum of costs / lower bound", "ratio", 1.0, max_ratio, (1.30, "target 1.30"))
    panel(w + 20, "planning seconds (1 thread)", "planning_seconds", 0.0, max(12.5, max_sec * 1.1),
          (12.0, "target 12 s (800 agents)"))
    for i, name in enumerate(sorted(series)):
        out.append(f'<rect x="{pad + i * 230}" y="{h + 40}" width="12" height="12" '
                   f'fill="{colors[i % len(colors)]}"/><text x="{pad + i * 230 + 16}" y="{h + 50}">{name}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plan", required=True, help="path to forklane-plan")
    ap.add_argument("--movingai", required=True, help="directory of MovingAI .map/.scen files")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--step", type=int, default=100, help="agent count step")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--maps", default="warehouse-10-20-10-2-1:even-1,warehouse-10-20-10-2-2:even-10,"
                    "warehouse-20-40-10-2-1:even-1,warehouse-20-40-10-2-2:even-1")
    args = ap.parse_args()
    if not os.path.isdir(args.movingai):
        sys.exit(f"run_bench: no MovingAI directory at {args.movingai} (set MOVINGAI=...)")
    os.makedirs(args.out, exist_ok=True)
    cases = []
    for spec in args.maps.split(","):
        name, scen = spec.split(":")
        mp = os.path.join(args.movingai, f"{name}.map")
        sc = os.path.join(args.movingai, f"{name}-{scen}.scen")
        if not (os.path.exists(mp) and os.path.exists(sc)):
            print(f"run_bench: {name}: files missing, skipped", file=sys.stderr)
            continue
        total = scen_agents(sc)
        counts = list(range(args.step, total + 1, args.step))
        if counts and counts[-1] != total:
            counts.append(total)
        for n in counts:
            cases.append((name, n, ["--map", mp, "--scen", sc, "--agents", str(n), "--turn_rate", "inf"]))
    here = os.path.dirname(os.path.abspath(__file__))
    scen_dir = os.path.join(here, "..", "sim", "scenarios")
    for mode in ["shortest", "time-windows", "time-windows+maneuvers"]:
        cases.append((f"paper-warehouse ({mode})", 6,
                      ["--map", os.path.join(scen_dir, "paper-warehouse.json"),
                       "--tasks", os.path.join(scen_dir, "paper-orders.json"), "--mode", mode]))
    cols = ["map", "agents", "planned", "planning_seconds", "sum_of_costs", "lower_bound", "ratio",
            "makespan", "turns", "conflicts", "peak_mb"]
    print(" | ".join(cols), flush=True)
    rows = []
    started = time.time()
    for i, (name, n, extra) in enumerate(cases):
        f = run_case(args.plan, extra, args.time_limit)
        row = {"map": name, "agents": str(n), **{k: f.get(k, "?") for k in cols[2:]}}
        rows.append(row)
        print(" | ".join(row[c] for c in cols) + f"   [{i + 1}/{len(cases)}, {time.time() - started:.0f} s]",
              flush=True)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(rows, f, indent=2)
    with open(os.path.join(args.out, "results.md"), "w") as f:
        f.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        for r in rows:
            f.write("| " + " | ".join(r[c] for c in cols) + " |\n")
    svg_chart(rows, os.path.join(args.out, "results.svg"))
    print(f"wrote {args.out}/results.md, results.json, results.svg")


if __name__ == "__main__":
    main()
