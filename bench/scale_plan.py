#!/usr/bin/env python3
"""The generated warehouse at growing fleet sizes: for each N, generate it
(sim/scenarios/generate_warehouse.py) and plan it with forklane-plan under
/usr/bin/time -v. Prints one row per size as it finishes and writes
results.md (the table of docs/benchmarks.md), results.json and results.svg
(planning time and peak memory against N) into --out.

usage: scale_plan.py --plan build/bin/forklane-plan --out build/scale-plan
                     [--sizes 10,100,300,1000,2000] [--seed 1] [--time_limit 1800]

Exit status 0 when every size was planned completely with no conflict, 1
otherwise (the table says which and why).
"""
import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
GENERATOR = os.path.join(HERE, "..", "sim", "scenarios", "generate_warehouse.py")
SUMMARY = re.compile(r"(\w+)=([^\s]+)")
COLUMNS = ["forklifts", "nodes", "arcs", "stations", "planned", "conflicts", "planning_seconds",
           "wall_seconds", "peak_mb", "sum_of_costs", "makespan", "ratio", "exit"]


def machine():
    cpu = "?"
    try:
        with open("/proc/cpuinfo") as f:
            m = re.search(r"model name\s*:\s*(.*)", f.read())
            cpu = m.group(1).strip() if m else cpu
        with open("/proc/meminfo") as f:
            mem_gib = int(re.search(r"MemTotal:\s*(\d+)", f.read()).group(1)) / 2**20
    except (OSError, AttributeError):
        mem_gib = 0
    return (f"{os.cpu_count()} x {cpu}, {mem_gib:.0f} GiB, {platform.system()} "
            f"{platform.release()}, load average {os.getloadavg()[0]:.1f} at the start")


def run_case(plan, out, n, seed, time_limit):
    gen = subprocess.run([sys.executable, GENERATOR, "--forklifts", str(n), "--seed", str(seed),
                          "--out", out], capture_output=True, text=True, check=True)
    sizes = dict(SUMMARY.findall(gen.stdout))
    stem = f"n{n}-s{seed}"
    cmd = ["/usr/bin/time", "-v", plan, "--map", sizes["map"], "--tasks", sizes["tasks"],
           "--out", os.path.join(out, f"plan-{stem}.json"), "--progress=false",
           "--list_problems=false", "--time_limit", str(time_limit)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    fields = dict(SUMMARY.findall(proc.stdout))
    row = {"forklifts": n, "nodes": sizes["nodes"], "arcs": sizes["arcs"],
           "stations": sizes["stations"], "exit": proc.returncode}
    for key in ("planned", "conflicts", "planning_seconds", "sum_of_costs", "makespan", "ratio"):
        row[key] = fields.get(key, "?")
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    row["peak_mb"] = f"{int(peak.group(1)) / 1024:.0f}" if peak else "?"
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", proc.stderr)
    if wall:
        secs = 0.0
        for part in wall.group(1).split(":"):
            secs = secs * 60 + float(part)
        row["wall_seconds"] = f"{secs:.1f}"
    else:
        row["wall_seconds"] = "?"
    # The planner's own complaints (unplanned forklifts), for the record.
    row["notes"] = " / ".join(l for l in proc.stderr.splitlines()
                              if l.startswith(("not planned", "forklane-plan:")))[:300]
    return row


def svg_chart(rows, path):
    """Planning seconds and peak MB against forklifts, log-log."""
    import math
    pts = [r for r in rows if r["planning_seconds"] not in ("?",)]
    w, h, pad = 460, 300, 55
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * w + 20}" height="{h + 40}" '
           'font-family="sans-serif" font-size="11">', '<rect width="100%" height="100%" fill="white"/>']

    def panel(x0, title, key, unit):
        vals = [float(r[key]) for r in pts if r[key] != "?"]
        if not vals:
            return
        lo_n, hi_n = math.log10(min(r["forklifts"] for r in pts)), math.log10(max(r["forklifts"] for r in pts))
        lo_v, hi_v = math.floor(math.log10(max(min(vals), 1e-3))), math.ceil(math.log10(max(vals)))
        hi_n, hi_v = max(hi_n, lo_n + 1), max(hi_v, lo_v + 1)
        def px(n): return x0 + pad + (w - pad - 15) * (math.log10(n) - lo_n) / (hi_n - lo_n)
        def py(v): return 30 + (h - 70) * (1 - (math.log10(max(v, 1e-3)) - lo_v) / (hi_v - lo_v))
        out.append(f'<text x="{x0 + w / 2}" y="18" text-anchor="middle" font-size="13">{title}</text>')
        out.append(f'<rect x="{x0 + pad}" y="30" width="{w - pad - 15}" height="{h - 70}" fill="none" stroke="#999"/>')
        for e in range(lo_v, hi_v + 1):
            y = py(10 ** e)
            out.append(f'<line x1="{x0 + pad}" y1="{y:.1f}" x2="{x0 + w - 15}" y2="{y:.1f}" stroke="#eee"/>')
            out.append(f'<text x="{x0 + pad - 5}" y="{y + 4:.1f}" text-anchor="end">{10 ** e:g} {unit}</text>')
        for r in pts:
            out.append(f'<text x="{px(r["forklifts"]):.1f}" y="{h - 25}" text-anchor="middle">{r["forklifts"]}</text>')
        out.append(f'<text x="{x0 + w / 2}" y="{h - 8}" text-anchor="middle">forklifts (log scale)</text>')
        xy = [(px(r["forklifts"]), py(float(r[key]))) for r in pts if r[key] != "?"]
        out.append('<polyline fill="none" stroke="#1f77b4" stroke-width="2" points="'
                   + " ".join(f"{x:.1f},{y:.1f}" for x, y in xy) + '"/>')
        for (x, y), r in zip(xy, pts):
            ok = str(r["exit"]) == "0"
            out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{"#1f77b4" if ok else "#d62728"}">'
                       f'<title>{r["forklifts"]} forklifts: {r[key]} {unit}, exit {r["exit"]}</title></circle>')

    panel(0, "forklane-plan: planning time", "planning_seconds", "s")
    panel(w + 20, "forklane-plan: peak memory", "peak_mb", "MB")
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plan", required=True, help="the forklane-plan binary")
    parser.add_argument("--out", required=True, help="directory for the warehouses, plans and results")
    parser.add_argument("--sizes", default="10,100,300,1000,2000", help="fleet sizes, comma-separated")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--time_limit", type=float, default=1800.0,
                        help="forklane-plan's --time_limit per size, s (default 1800)")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    sizes = [int(s) for s in re.split(r"[,\s]+", args.sizes.strip()) if s]
    started = datetime.datetime.now().astimezone()
    mach = machine()
    header = f"{started:%Y-%m-%d %H:%M %Z}, {mach}"
    print(header)
    print(" ".join(COLUMNS))
    rows = []
    for n in sizes:
        row = run_case(args.plan, args.out, n, args.seed, args.time_limit)
        rows.append(row)
        print(" ".join(str(row[c]) for c in COLUMNS) + (f"  ({row['notes']})" if row["notes"] else ""),
              flush=True)
    md = [f"<!-- {header}; seed {args.seed}, --time_limit {args.time_limit:g} -->",
          "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    md += ["| " + " | ".join(str(r[c]) for c in COLUMNS) + " |" for r in rows]
    with open(os.path.join(args.out, "results.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"when": started.isoformat(), "machine": mach, "seed": args.seed,
                   "rows": rows}, f, indent=1)
    svg_chart(rows, os.path.join(args.out, "results.svg"))
    print(f"results: {args.out}/results.md, results.json, results.svg")
    return 0 if all(str(r["exit"]) == "0" and r["conflicts"] == "0" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
