#!/usr/bin/env python3
"""Writes the paper's warehouse scenario (Vivaldini et al. 2010, section IV).

Produces paper-warehouse.json (the map, docs/map-format.md),
paper-orders.json (the tasks, docs/task-format.md) and paper-faults.json (the
same tasks with a "faults" section for forklane-warehouse, docs/faults.md)
next to this script.
The layout is described in README.md. Python 3 standard library only.

    python3 sim/scenarios/generate_paper_warehouse.py
"""
import json
import os

AISLE_Y = [3, 9, 15, 21, 27]            # aisles 1..5, running along x
CROSS_X = {"W": 5, "M": 25, "E": 45}    # cross-aisles, running along y
SLOT_X = [9, 13, 17, 21, 29, 33, 37, 41]  # shelf slots along each aisle
# Rack row -> (aisle it is served from, heading of a forklift facing it).
ROWS = {"A": (1, 90), "B": (2, 90), "C": (4, -90), "D": (5, -90)}
ONE_WAY_EAST = {3}                       # aisle 3: one-way lane to the dock
ONE_WAY_WEST = {5}                       # aisle 5: one-way return lane
DOCKS = [("P1", 9), ("P2", 15), ("P3", 21)]  # unloading platform, x = 48.5
CHARGER_Y = 27
DEPOT_Y = [6, 9, 12, 15, 18, 21]         # depots D1..D6 at x = 1.5
DOCK_SPEED = 0.5                          # m/s on the platform spurs

# Orders: forklift -> (depot index, [(pickup, dropoff), ...]); forklift k is
# released at k * RELEASE_STEP seconds (k = 0..5).
RELEASE_STEP = 5
ORDERS = [
    ("F1", 1, [("D-05", "dock-2"), ("A-02", "dock-1")]),
    ("F2", 2, [("A-03", "dock-3"), ("D-04", "dock-2")]),
    ("F3", 3, [("A-06", "dock-3"), ("B-05", "dock-2")]),
    ("F4", 4, [("C-06", "dock-2"), ("B-06", "dock-3")]),
    ("F5", 5, [("C-03", "dock-3"), ("A-08", "dock-2")]),
    ("F6", 6, [("A-05", "dock-3"), ("C-04", "dock-1")]),
]


def aisle_node(a, x):
    """Id of the node of aisle `a` (1-based) at `x`."""
    for name, cx in CROSS_X.items():
        if cx == x:
            return f"{name}-{AISLE_Y[a - 1]:02d}"
    for row, (aisle, _) in ROWS.items():
        if aisle == a:
            return f"{row}-{SLOT_X.index(x) + 1:02d}"
    return f"a{a}-{x:02d}"


def build_map():
    nodes, arcs, stations = [], [], []

    def node(nid, x, y, kind=None):
        n = {"id": nid, "x": x, "y": y}
        if kind:
            n["kind"] = kind
        nodes.append(n)

    def arc(a, b, two_way=True, speed=None):
        e = {"from": a, "to": b}
        if not two_way:
            e["two_way"] = False
        if speed:
            e["speed_limit"] = speed
        arcs.append(e)

    served = {aisle: (row, h) for row, (aisle, h) in ROWS.items()}
    xs = sorted(list(CROSS_X.values()) + SLOT_X)
    for a, y in enumerate(AISLE_Y, start=1):
        for x in xs:
            is_cross = x in CROSS_X.values()
            kind = "intersection" if is_cross else ("shelf" if a in served else None)
            node(aisle_node(a, x), x, y, kind)
        for x0, x1 in zip(xs, xs[1:]):
            if a in ONE_WAY_WEST:
                arc(aisle_node(a, x1), aisle_node(a, x0), two_way=False)
            else:
                arc(aisle_node(a, x0), aisle_node(a, x1), two_way=a not in ONE_WAY_EAST)
        if a in served:
            row, heading = served[a]
            for i, x in enumerate(SLOT_X, start=1):
                stations.append({"id": f"{row}-{i:02d}", "node": aisle_node(a, x),
                                 "kind": "loading", "heading_deg": heading})
    # Cross-aisles: a node between every two aisles.
    for name, x in CROSS_X.items():
        ys = []
        for y0, y1 in zip(AISLE_Y, AISLE_Y[1:]):
            ym = (y0 + y1) // 2
            node(f"{name}-{ym:02d}", x, ym)
            ys += [y0, ym]
        ys.append(AISLE_Y[-1])
        for y0, y1 in zip(ys, ys[1:]):
            arc(f"{name}-{y0:02d}", f"{name}-{y1:02d}")
    # The unloading/charging platform along the east wall.
    for i, (nid, y) in enumerate(DOCKS, start=1):
        node(nid, 48.5, y, "unloading")
        arc(f"E-{y:02d}", nid, speed=DOCK_SPEED)
        stations.append({"id": f"dock-{i}", "node": nid, "kind": "unloading", "heading_deg": 0})
    node("CH", 48.5, CHARGER_Y, "charger")
    arc(f"E-{CHARGER_Y:02d}", "CH", speed=DOCK_SPEED)
    stations.append({"id": "charger", "node": "CH", "kind": "charger"})
    # Depots along the west wall.
    for i, y in enumerate(DEPOT_Y, start=1):
        node(f"D{i}", 1.5, y, "depot")
        arc(f"D{i}", f"W-{y:02d}")
        stations.append({"id": f"depot-{i}", "node": f"D{i}", "kind": "depot"})
    return {
        "name": "paper-warehouse",
        "description": "Vivaldini et al. 2010, section IV: a 50 x 30 m warehouse, four rack rows, "
                       "an unloading/charging platform on the east wall, six depots on the west "
                       "wall (sim/scenarios/README.md)",
        "nodes": nodes,
        "arcs": arcs,
        "stations": stations,
    }


def build_orders():
    forklifts = []
    for k, (fid, depot, tasks) in enumerate(ORDERS):
        forklifts.append({
            "id": fid,
            "start": f"D{depot}",
            "heading_deg": 0,
            "release": k * RELEASE_STEP,
            "depot": f"depot-{depot}",
            "tasks": [{"id": f"{fid}-T{j}", "pickup": p, "dropoff": d}
                      for j, (p, d) in enumerate(tasks, start=1)],
        })
    return {"forklifts": forklifts}


# Injected while the paper's orders run (warehouse seconds; docs/faults.md):
# a pallet across aisle A, a box at the edge of the same aisle, a battery
# that must be charged.
FAULTS = [
    {"at_s": 240, "fault": {"kind": "FAULT_KIND_BLOCK_ARC", "arc": {"from": "A-02", "to": "A-03"}}},
    {"at_s": 300, "fault": {"kind": "FAULT_KIND_OBSTACLE", "position": {"x": 15.0, "y": 3.9},
                            "radius_m": 0.2}},
    {"at_s": 420, "fault": {"kind": "FAULT_KIND_DRAIN_BATTERY", "forklift_id": "F3",
                            "battery_level": 0.1, "drain_s": 20}},
]


def build_faults():
    return dict(build_orders(), faults=FAULTS)


def write(path, obj, one_per_line):
    """Writes `obj` with one list element per line for the given keys."""
    parts = ["{"]
    items = list(obj.items())
    for k, (key, value) in enumerate(items):
        sep = "," if k + 1 < len(items) else ""
        if key in one_per_line:
            parts.append(f'  "{key}": [')
            for j, el in enumerate(value):
                parts.append("    " + json.dumps(el) + ("," if j + 1 < len(value) else ""))
            parts.append("  ]" + sep)
        else:
            parts.append(f'  "{key}": ' + json.dumps(value) + sep)
    parts.append("}")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    write(os.path.join(here, "paper-warehouse.json"), build_map(), {"nodes", "arcs", "stations"})
    write(os.path.join(here, "paper-orders.json"), build_orders(), {"forklifts"})
    write(os.path.join(here, "paper-faults.json"), build_faults(), {"forklifts", "faults"})


if __name__ == "__main__":
    main()
