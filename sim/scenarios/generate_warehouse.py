#!/usr/bin/env python3
"""Writes a warehouse of any size, and its orders, for a fleet of N forklifts.

    python3 sim/scenarios/generate_warehouse.py --forklifts 100 --seed 1 --out /tmp/w

writes /tmp/w/warehouse-n100-s1.json (the map, docs/map-format.md) and
/tmp/w/orders-n100-s1.json (the forklifts and their tasks, docs/task-format.md:
what forklane-plan --tasks and forklane-warehouse --scenario read), and prints
one summary line. The same (N, seed, flags) always gives the same bytes.

The layout grows with N (docs/generated-warehouse.md has the picture and the
rules): a dock row of unloading stations along the south wall, rack rows and
one-way aisles with shelf slots (loading stations facing the rack), cross-aisles
every few slots, and a parking zone along the north wall with one depot per
forklift and a charger for about every ten. Python 3 standard library only.
"""
import argparse
import math
import os
import random
import re
import sys

from generate_paper_warehouse import write

LAYOUT = 1  # bump when the same flags would give a different warehouse

# Geometry, metres. x runs east, y north.
SLOT_PITCH = 3.0        # between two shelf slots (and every node) along a lane
SLOTS_PER_BLOCK = 4     # shelf slots between two cross-aisles
AISLE_PITCH = 6.0       # a 3 m aisle and a 3 m rack row
DOCK_SPUR = 4.0         # dock lane -> dock node, into the dock door
PARK_SPUR = 3.0         # parking lane -> depot or charger node
FIRST_PARKING = 9.0     # top aisle -> first parking lane (rack row, then spurs)
PARKING_PITCH = 8.0     # parking lane -> the next (two spurs and a gap)
SPUR_SPEED = 0.5        # m/s into and out of docks and chargers, like the paper's
AISLE_SPEED = 1.0       # m/s between the racks; the main lanes have no limit
FORKLIFTS_PER_DOCK = 8
FORKLIFTS_PER_CHARGER = 10
MIN_FORKLIFTS, MAX_FORKLIFTS = 1, 5000


def project_version():
    """The project's version (CMakeLists.txt), as the C++ binaries print it."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "CMakeLists.txt")
    try:
        with open(path, encoding="utf-8") as f:
            m = re.search(r"project\(forklane VERSION ([0-9.]+)", f.read())
        return m.group(1) if m else "unknown"
    except OSError:
        return "unknown"


class Rng:
    """Seeded choices built on random.random() alone, the one part of Python's
    random module whose sequence is guaranteed not to change between versions
    (shuffle and randrange are not)."""

    def __init__(self, seed):
        self._r = random.Random(seed)

    def below(self, n):
        return min(int(self._r.random() * n), n - 1)

    def shuffle(self, items):
        for i in range(len(items) - 1, 0, -1):
            j = self.below(i + 1)
            items[i], items[j] = items[j], items[i]
        return items


def fmt(v):
    """A coordinate as the JSON should show it: 12 rather than 12.0."""
    return int(v) if float(v).is_integer() else round(v, 3)


class Layout:
    """The sizes that follow from N: blocks along x, aisles, docks, chargers,
    parking lanes."""

    def __init__(self, forklifts):
        n = forklifts
        self.forklifts = n
        # About one block (4 slots of one aisle) per forklift: about as many
        # metres wide as deep (blocks are 15 m wide, aisles 6 m apart), but at
        # least wide enough for a dock per 8 forklifts along the south wall
        # (one per 3 m column), which makes big warehouses wider than deep.
        # The number of blocks is odd and the number of lanes (dock lane,
        # aisles, parking lanes) even, so that the one-way lanes round the
        # edge make a loop (see build).
        want_docks = math.ceil(n / FORKLIFTS_PER_DOCK)
        blocks = max(math.ceil(math.sqrt(n / 2)), math.ceil((want_docks - 1) / (SLOTS_PER_BLOCK + 1)))
        self.blocks = max(3, blocks | 1)
        self.aisles = max(2, math.ceil(n / self.blocks))
        self.columns = self.blocks * (SLOTS_PER_BLOCK + 1) + 1  # node columns 0..columns-1
        self.docks = max(2, min(self.columns, want_docks))
        self.chargers = max(1, math.ceil(n / FORKLIFTS_PER_CHARGER))
        per_lane = 2 * SLOTS_PER_BLOCK * self.blocks  # parking bays on both sides
        self.parking_lanes = math.ceil((n + self.chargers) / per_lane)
        if (1 + self.aisles + self.parking_lanes) % 2 == 1:
            self.aisles += 1

    def is_cross(self, c):
        return c % (SLOTS_PER_BLOCK + 1) == 0

    def x(self, c):
        return c * SLOT_PITCH

    def aisle_y(self, k):  # k = 1..aisles
        return k * AISLE_PITCH

    def parking_y(self, q):  # q = 1..parking_lanes
        return self.aisle_y(self.aisles) + FIRST_PARKING + (q - 1) * PARKING_PITCH

    def width(self):
        return self.x(self.columns - 1)


def build(forklifts, seed, orders_per_forklift, release_spacing):
    lay = Layout(forklifts)
    rng = Rng(seed)
    nodes, arcs, stations = [], [], []
    cross_cols = [c for c in range(lay.columns) if lay.is_cross(c)]

    def node(nid, x, y, kind):
        nodes.append({"id": nid, "x": fmt(x), "y": fmt(y), "kind": kind})

    def arc(a, b, two_way=True, speed=None):
        e = {"from": a, "to": b}
        if not two_way:
            e["two_way"] = False
        if speed:
            e["speed_limit"] = speed
        arcs.append(e)

    def lane(ids, east, speed=None):
        """One-way arcs along a row of node ids listed west to east."""
        for a, b in zip(ids, ids[1:]):
            arc(*((a, b) if east else (b, a)), two_way=False, speed=speed)

    # Every lane is one-way: a two-way lane of one track is, for forklifts in
    # opposite directions, one resource from end to end (they cannot pass).
    # The horizontal lines, south to north, alternate: the dock lane (line 0)
    # runs west, aisle 1 east, aisle 2 west, ..., then the parking lanes; the
    # cross-aisles alternate too: the west wall (0) runs north, cross-aisle 1
    # south, ..., the east wall (odd) south. With an even number of lines the
    # top one runs east, so the edge is one loop and every node can reach
    # every other one (checked below).
    lines = []  # (name prefix, y)
    dock_lane = [f"dl-{c}" for c in range(lay.columns)]
    for c, nid in enumerate(dock_lane):
        node(nid, lay.x(c), 0.0, "intersection" if lay.is_cross(c) else "aisle")
    lane(dock_lane, east=False)
    lines.append(("dl", 0.0))

    # Aisles, between the rack rows. A slot on an odd column serves the rack
    # north of the aisle, on an even column the one south of it, so every bay
    # of a rack row is served from exactly one aisle (rack row r lies between
    # aisles r-1 and r; rack 1 between the dock lane and aisle 1).
    for k in range(1, lay.aisles + 1):
        y = lay.aisle_y(k)
        ids = [f"a{k}-{c}" for c in range(lay.columns)]
        for c, nid in enumerate(ids):
            node(nid, lay.x(c), y, "intersection" if lay.is_cross(c) else "shelf")
        lane(ids, east=(k % 2 == 1), speed=AISLE_SPEED)
        for c in range(lay.columns):
            if lay.is_cross(c):
                continue
            north = c % 2 == 1
            rack = k + 1 if north else k
            stations.append({"id": f"R{rack}-{c}", "node": ids[c], "kind": "loading",
                             "heading_deg": 90 if north else -90})
        lines.append((f"a{k}", y))

    # The parking zone: lanes with a bay on both sides of every slot column;
    # the bays, spread evenly, are the depots and the chargers.
    bays = []  # (node id of the lane, x, y of the bay, side +1 north / -1 south)
    for q in range(1, lay.parking_lanes + 1):
        y = lay.parking_y(q)
        ids = [f"pl{q}-{c}" for c in range(lay.columns)]
        for c, nid in enumerate(ids):
            node(nid, lay.x(c), y, "intersection" if lay.is_cross(c) else "aisle")
            if not lay.is_cross(c):
                bays.append((nid, lay.x(c), y - PARK_SPUR, -1))
                bays.append((nid, lay.x(c), y + PARK_SPUR, +1))
        lane(ids, east=((lay.aisles + q) % 2 == 1))
        lines.append((f"pl{q}", y))

    # Cross-aisles at every 5th column, from the dock lane to the last parking
    # lane, with a node midway between two lines.
    for j, c in enumerate(cross_cols):
        for r in range(len(lines) - 1):
            (p0, y0), (p1, y1) = lines[r], lines[r + 1]
            ids = [f"{p0}-{c}", f"x{j}-{r}", f"{p1}-{c}"]
            node(ids[1], lay.x(c), (y0 + y1) / 2, "aisle")
            for a, b in zip(ids, ids[1:]):
                arc(*((b, a) if j % 2 == 1 else (a, b)), two_way=False)

    # The dock row: dead-end spurs south of the dock lane, spread evenly; a
    # forklift unloads facing the south wall and turns round to leave.
    for d in range(lay.docks):
        c = min(lay.columns - 1, int((d + 0.5) * lay.columns / lay.docks))
        nid = f"P{d + 1}"
        node(nid, lay.x(c), -DOCK_SPUR, "unloading")
        arc(dock_lane[c], nid, speed=SPUR_SPEED)
        stations.append({"id": f"dock-{d + 1}", "node": nid, "kind": "unloading",
                         "heading_deg": -90})

    # Depots and chargers in the parking bays.
    spots = forklifts + lay.chargers
    chosen = [bays[int((m + 0.5) * len(bays) / spots)] for m in range(spots)]
    charger_at = {int((m + 0.5) * spots / lay.chargers) for m in range(lay.chargers)}
    # A depot's or charger's station has its node's id (short labels in the
    # pictures).
    depots = []  # (node and station id, heading facing the lane)
    chargers = 0
    for m, (lane_id, x, y, side) in enumerate(chosen):
        if m in charger_at:
            chargers += 1
            nid = f"CH{chargers}"
            node(nid, x, y, "charger")
            arc(lane_id, nid, speed=SPUR_SPEED)
            stations.append({"id": nid, "node": nid, "kind": "charger"})
        else:
            nid = f"D{len(depots) + 1}"
            node(nid, x, y, "depot")
            arc(lane_id, nid)
            stations.append({"id": nid, "node": nid, "kind": "depot"})
            depots.append((nid, -90 if side > 0 else 90))

    width, depth = lay.width(), lay.parking_y(lay.parking_lanes) + PARK_SPUR + DOCK_SPUR
    warehouse = {
        "name": f"generated-n{forklifts}-s{seed}",
        "description": (
            f"sim/scenarios/generate_warehouse.py --forklifts {forklifts} --seed {seed} "
            f"(layout {LAYOUT}): {fmt(width)} x {fmt(depth)} m, {lay.aisles} one-way aisles "
            f"x {lay.blocks} blocks of {SLOTS_PER_BLOCK} slots, {len(cross_cols)} cross-aisles, "
            f"{lay.docks} docks, {lay.parking_lanes} parking lanes with {forklifts} depots and "
            f"{lay.chargers} chargers (docs/generated-warehouse.md)"),
        "nodes": nodes,
        "arcs": arcs,
        "stations": stations,
    }

    # Orders. Forklift F<k> is the k-th released; its depot is drawn with the
    # seed, so releases are spread over the parking zone. Pickups are drawn
    # without repetition while slots last; dropoffs are spread evenly over the
    # docks in a seeded order.
    loading = [s["id"] for s in stations if s["kind"] == "loading"]
    docks = [s["id"] for s in stations if s["kind"] == "unloading"]
    rng.shuffle(depots)
    total = forklifts * orders_per_forklift
    pickups = []
    while len(pickups) < total:
        pickups += rng.shuffle(list(loading))
    dropoffs = rng.shuffle([docks[t % len(docks)] for t in range(total)])
    fleet = []
    for k in range(forklifts):
        nid, heading = depots[k]
        fid = f"F{k + 1}"
        tasks = []
        for t in range(orders_per_forklift):
            i = k * orders_per_forklift + t
            tasks.append({"id": f"{fid}-T{t + 1}", "pickup": pickups[i], "dropoff": dropoffs[i]})
        fleet.append({"id": fid, "start": nid, "heading_deg": heading,
                      "release": fmt(round(k * release_spacing, 3)), "depot": nid,
                      "tasks": tasks})
    summary = {
        "forklifts": forklifts, "seed": seed, "nodes": len(nodes), "arcs": len(arcs),
        "one_way_arcs": sum(1 for a in arcs if a.get("two_way") is False),
        "stations": len(stations), "loading": len(loading), "docks": len(docks),
        "depots": len(depots), "chargers": lay.chargers, "tasks": total,
        "aisles": lay.aisles, "blocks": lay.blocks, "width_m": fmt(width), "depth_m": fmt(depth),
    }
    return warehouse, {"forklifts": fleet}, summary


def strongly_connected(warehouse):
    """Whether every node can reach every other one (Kosaraju, iterative)."""
    ids = [n["id"] for n in warehouse["nodes"]]
    fwd = {i: [] for i in ids}
    back = {i: [] for i in ids}
    for a in warehouse["arcs"]:
        fwd[a["from"]].append(a["to"])
        back[a["to"]].append(a["from"])
        if a.get("two_way", True):
            fwd[a["to"]].append(a["from"])
            back[a["from"]].append(a["to"])

    def reach(adj):
        seen, todo = {ids[0]}, [ids[0]]
        while todo:
            for m in adj[todo.pop()]:
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return len(seen) == len(ids)

    return reach(fwd) and reach(back)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="generate_warehouse.py",
        description="Writes a warehouse that grows with its fleet (a map, docs/map-format.md) "
                    "and its orders (a task file, docs/task-format.md) for forklane-plan --tasks "
                    "and forklane-warehouse --scenario. Deterministic for the same flags. "
                    "Layout: docs/generated-warehouse.md.")
    parser.add_argument("--forklifts", type=int, required=True,
                        help=f"fleet size N ({MIN_FORKLIFTS}..{MAX_FORKLIFTS}; tested 10..2000)")
    parser.add_argument("--seed", type=int, default=1,
                        help="draws the depots' order and the orders (default 1); the layout "
                             "depends on N only")
    parser.add_argument("--out", required=True,
                        help="directory for warehouse-n<N>-s<seed>.json and "
                             "orders-n<N>-s<seed>.json (created if missing)")
    parser.add_argument("--orders_per_forklift", "--orders-per-forklift", type=int, default=2,
                        help="tasks (pickup -> dropoff) per forklift (default 2, as in the "
                             "paper's scenario); more make a longer run")
    parser.add_argument("--release_spacing", "--release-spacing", type=float, default=2.0,
                        help="seconds between the releases of two forklifts (default 2): F1 "
                             "leaves at 0, F<k> at (k-1) times this")
    parser.add_argument("--version", action="version",
                        version=f"generate_warehouse.py (forklane {project_version()}, "
                                f"layout {LAYOUT})")
    args = parser.parse_args(argv)
    if not MIN_FORKLIFTS <= args.forklifts <= MAX_FORKLIFTS:
        parser.error(f"--forklifts must be in {MIN_FORKLIFTS}..{MAX_FORKLIFTS}, "
                     f"got {args.forklifts}")
    if args.orders_per_forklift < 0:
        parser.error(f"--orders_per_forklift must be >= 0, got {args.orders_per_forklift}")
    if not (args.release_spacing >= 0 and math.isfinite(args.release_spacing)):
        parser.error(f"--release_spacing must be a number >= 0, got {args.release_spacing}")

    warehouse, orders, summary = build(args.forklifts, args.seed, args.orders_per_forklift,
                                       args.release_spacing)
    if not strongly_connected(warehouse):  # a bug in the layout rules, never the input
        sys.exit("generate_warehouse.py: internal error: the map is not strongly connected")
    os.makedirs(args.out, exist_ok=True)
    stem = f"n{args.forklifts}-s{args.seed}"
    map_path = os.path.join(args.out, f"warehouse-{stem}.json")
    orders_path = os.path.join(args.out, f"orders-{stem}.json")
    write(map_path, warehouse, {"nodes", "arcs", "stations"})
    write(orders_path, orders, {"forklifts"})
    print(" ".join(f"{k}={v}" for k, v in summary.items()) + f" map={map_path} tasks={orders_path}")


if __name__ == "__main__":
    main()
