#!/usr/bin/env python3
"""The warehouse at scale (docs/benchmarks.md): the table and the picture.

Reads the reports of `make load` runs (build/load/report.json, one per fleet
size, copied aside) and writes the scaling table (Markdown, to stdout) and
the picture of report handling and the fleet monitor's CPU against the fleet
size (SVG).

  bench/load_scaling.py --svg docs/load-scaling.svg --date 2026-12-23 r10.json r100.json ...
"""
import argparse
import json
import math
import sys


def load(path):
    try:
        with open(path) as f:
            r = json.load(f)
    except OSError as e:
        sys.exit(f"load_scaling: {path}: {e.strerror}")
    except json.JSONDecodeError as e:
        sys.exit(f"load_scaling: {path}: not JSON ({e})")
    for key in ("forklifts", "report_handling_p50_ms", "report_handling_p99_ms", "services"):
        if key not in r:
            sys.exit(f"load_scaling: {path}: no '{key}' (is it a forklane-load report?)")
    if "fleet-monitor" not in r["services"]:
        sys.exit(f"load_scaling: {path}: no fleet-monitor in 'services'")
    return r


def row(r):
    m = r["services"]["fleet-monitor"]
    rps = r["reports_sent"] / r["duration_s"]
    return (f"| {int(r['forklifts']):,} | {r['duration_s']:.0f} | {rps:,.0f} | "
            f"{r['report_handling_p50_ms']:.1f} / {r['report_handling_p99_ms']:.1f} ms | "
            f"{m['cpu_cores_mean']:.2f} / {m['cpu_cores_peak']:.2f} cores, {m['rss_mb_peak']:.0f} MB | "
            f"{r['submit_p99_ms']:.0f} ms | {r['route_delivery_p99_ms']:.0f} ms | "
            f"{r['routing_plan_p50_ms']:.1f} / {r['routing_plan_p99_ms']:.1f} ms | "
            f"{r['false_alerts']:.0f}, {r['dropped_streams']:.0f}, {r['conflicts']:.0f} |")


def svg(reports, date):
    left, right, top, bottom = 70, 690, 40, 360
    sizes = [r["forklifts"] for r in reports]
    lo, hi = min(sizes), max(sizes)
    span = math.log(hi / lo) if hi > lo else 1.0

    def x(n):
        return left + (right - left) * (math.log(n / lo) / span if hi > lo else 0.5)

    def y_ms(ms):  # 0.1 ms .. 1000 ms, log
        ms = min(max(ms, 0.1), 1000.0)
        return bottom - (bottom - top) * math.log10(ms / 0.1) / 4.0

    def y_cores(c):  # 0 .. 1.2 cores
        return bottom - (bottom - top) * min(max(c, 0.0), 1.2) / 1.2

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="760" height="420" font-family="sans-serif" font-size="12">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{left}" y="22" font-size="14" font-weight="bold">make load: the fleet monitor as the fleet grows '
           f'(10 Hz reports, {date}, 2 cores)</text>',
           f'<rect x="{left}" y="{top}" width="{right - left}" height="{bottom - top}" fill="none" stroke="#888"/>']
    for ms, label in ((0.1, "0.1 ms"), (1, "1 ms"), (10, "10 ms"), (100, "100 ms"), (1000, "1000 ms")):
        yy = y_ms(ms)
        out.append(f'<line x1="{left}" x2="{right}" y1="{yy:.1f}" y2="{yy:.1f}" stroke="#eee"/>'
                   f'<text x="{left - 6}" y="{yy + 4:.1f}" text-anchor="end">{label}</text>')
    for c in (0, 0.4, 0.8, 1.2):
        out.append(f'<text x="{right + 6}" y="{y_cores(c) + 4:.1f}" fill="#2a7">{c:g}</text>')
    out.append(f'<text x="{right + 6}" y="{top - 8}" fill="#2a7">cores</text>')
    out.append(f'<line x1="{left}" x2="{right}" y1="{y_ms(50):.1f}" y2="{y_ms(50):.1f}" stroke="#d33" '
               f'stroke-dasharray="4 4"/><text x="{left + 130}" y="{y_ms(50) - 4:.1f}" fill="#d33">target p99 50 ms</text>')
    out.append(f'<line x1="{left}" x2="{right}" y1="{y_cores(1):.1f}" y2="{y_cores(1):.1f}" stroke="#2a7" '
               f'stroke-dasharray="2 4"/><text x="{right - 6}" y="{y_cores(1) - 4:.1f}" fill="#2a7" '
               f'text-anchor="end">one core</text>')
    for n in sizes:
        out.append(f'<text x="{x(n):.1f}" y="{bottom + 18}" text-anchor="middle">{int(n)}</text>')
    out.append(f'<text x="{(left + right) / 2 + 10:.1f}" y="{bottom + 40}" text-anchor="middle">forklifts (log scale)</text>')
    series = [
        ("#c22", "report handling p99 (ms, left)", lambda r: y_ms(r["report_handling_p99_ms"])),
        ("#36c", "report handling p50 (ms, left)", lambda r: y_ms(r["report_handling_p50_ms"])),
        ("#2a7", "fleet monitor CPU, mean (cores, right)",
         lambda r: y_cores(r["services"]["fleet-monitor"]["cpu_cores_mean"])),
    ]
    for i, (colour, label, f) in enumerate(series):
        pts = [(x(r["forklifts"]), f(r)) for r in reports]
        out.append('<polyline points="' + " ".join(f"{a:.1f},{b:.1f}" for a, b in pts) +
                   f'" fill="none" stroke="{colour}" stroke-width="2"/>')
        out.extend(f'<circle cx="{a:.1f}" cy="{b:.1f}" r="3" fill="{colour}"/>' for a, b in pts)
        out.append(f'<text x="{left + 10}" y="{top + 16 + 16 * i}" fill="{colour}">{label}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("reports", nargs="+", help="forklane-load report.json files, one per fleet size")
    p.add_argument("--svg", help="write the picture here")
    p.add_argument("--date", default="", help="the date the runs were made, for the picture's title")
    a = p.parse_args()
    reports = sorted((load(f) for f in a.reports), key=lambda r: r["forklifts"])
    print("| forklifts | wall s | reports/s | report handling p50 / p99 | fleet monitor CPU mean / peak, RSS | "
          "order submit p99 | route delivery p99 | routing plan p50 / p99 | false alerts, dropped, conflicts |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in reports:
        print(row(r))
    if a.svg:
        with open(a.svg, "w") as f:
            f.write(svg(reports, a.date))


if __name__ == "__main__":
    main()
