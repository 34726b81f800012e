#!/usr/bin/env python3
"""The HTTP side of tests/e2e/compose_test.sh: the gateway's REST API
(docs/api.md) and Prometheus's HTTP API, from the host, with the standard
library only. Each subcommand checks one thing, prints what it found, and
exits 0 when it holds, 1 when it does not (the reason on stderr)."""

import argparse
import json
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

DONE = "ORDER_STATE_DONE"
FINAL = {DONE, "ORDER_STATE_FAILED", "ORDER_STATE_CANCELLED"}


class CheckFailed(Exception):
    """A check that does not hold; its message says what was found."""


class Fatal(CheckFailed):
    """A check that can no longer come to hold: polling stops."""


def request(method, url, body=None, timeout=10.0):
    """The decoded JSON reply of one HTTP call; CheckFailed on an HTTP error."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as reply:
            return json.loads(reply.read().decode())
    except urllib.error.HTTPError as error:
        raise CheckFailed(f"{method} {url}: HTTP {error.code}: {error.read().decode(errors='replace')}")
    except (urllib.error.URLError, OSError) as error:
        raise CheckFailed(f"{method} {url}: no reply: {error}")


def poll(what, timeout, step, probe):
    """Calls probe() until it returns a value other than None, or raises
    CheckFailed naming `what` and probe's last complaint after `timeout` s."""
    end = time.monotonic() + timeout
    last = "no answer yet"
    while True:
        try:
            value = probe()
            if value is not None:
                return value
        except Fatal:
            raise
        except CheckFailed as error:
            last = str(error)
        if time.monotonic() >= end:
            raise CheckFailed(f"{what}: not within {timeout:g} s; last: {last}")
        time.sleep(step)


def scenario_orders(path, prefix):
    """(request_id, pickup, dropoff) of every task of a task file
    (docs/task-format.md), in file order, as forklane-warehouse submits them."""
    with open(path, encoding="utf-8") as f:
        scenario = json.load(f)
    return [(f"{prefix}-{task['id']}", task["pickup"], task["dropoff"])
            for forklift in scenario["forklifts"] for task in forklift["tasks"]]


def cmd_submit(args):
    ids = []
    for request_id, pickup, dropoff in scenario_orders(args.scenario, args.prefix):
        body = {"pickup_station": pickup, "dropoff_station": dropoff, "pallets": 1,
                "request_id": request_id}
        # A retry is safe: the request id makes the submission idempotent.
        order = poll(f"POST /v1/orders {request_id}", 30, 1,
                     lambda: request("POST", f"{args.gateway}/v1/orders", body))
        ids.append(order["id"])
    with open(args.ids_file, "w", encoding="utf-8") as f:
        f.write("\n".join(ids) + "\n")
    print(f"submitted {len(ids)} orders: {' '.join(ids)}")


def read_ids(path):
    with open(path, encoding="utf-8") as f:
        return [line.strip() for line in f if line.strip()]


def orders_by_id(gateway):
    return {o["id"]: o for o in request("GET", f"{gateway}/v1/orders").get("orders", [])}


def wrecks(gateway):
    """The wrecks the fleet monitor lists: {fault id: forklift id}
    (docs/faults.md, "Wrecks")."""
    return {f["id"]: f.get("forkliftId", "") for f in request("GET", f"{gateway}/v1/faults").get("faults", [])
            if f.get("kind") == "FAULT_KIND_KILL_FORKLIFT" and "position" in f}


def cmd_wait_wreck(args):
    """Waits until the fleet monitor lists the wreck of --victim: it took the
    silent forklift out of service where it stopped."""
    def probe():
        found = [i for i, forklift in wrecks(args.gateway).items() if forklift == args.victim]
        if not found:
            raise CheckFailed(f"no wreck of {args.victim} listed")
        return found[0]

    print(f"wreck {poll(f'the wreck of {args.victim}', args.timeout, 0.1, probe)} of {args.victim} listed")


def cmd_wait_done(args):
    ids = read_ids(args.ids_file)
    started = time.monotonic()
    last_line = ""
    seen = {}  # wreck fault id -> when first seen

    def tow_wrecks():
        # As the operator does (docs/faults.md, "Clearing"): orders that can
        # only be served through a wreck wait until it is towed away.
        now = time.monotonic()
        for fault, forklift in wrecks(args.gateway).items():
            seen.setdefault(fault, now)
            if now - seen[fault] >= args.tow_wrecks_after:
                request("POST", f"{args.gateway}/v1/faults/{fault}:clear", {})
                print(f"  towed away the wreck of {forklift} ({fault}) after {now - started:.0f} s", flush=True)

    def probe():
        nonlocal last_line
        if args.tow_wrecks_after is not None:
            tow_wrecks()
        orders = orders_by_id(args.gateway)
        missing = [i for i in ids if i not in orders]
        if missing:
            raise CheckFailed(f"orders unknown to the gateway: {' '.join(missing)}")
        states = [orders[i].get("state", "") for i in ids]
        line = f"  {sum(s == DONE for s in states)}/{len(ids)} done"
        if line != last_line:
            print(f"{line} after {time.monotonic() - started:.0f} s", flush=True)
            last_line = line
        bad = [f"{i} {orders[i].get('state')}" for i in ids if orders[i].get("state") in FINAL - {DONE}]
        if bad:
            raise Fatal(f"orders ended without being done: {', '.join(bad)}")
        if all(s == DONE for s in states):
            return orders
        waiting = [f"{i} {orders[i].get('state', '').replace('ORDER_STATE_', '')}"
                   f"{' (' + orders[i]['forkliftId'] + ')' if orders[i].get('forkliftId') else ''}"
                   for i in ids if orders[i].get("state") != DONE]
        raise CheckFailed(f"{line.strip()}; not done: {', '.join(waiting)}")

    poll(f"{len(ids)} orders done", args.timeout, 0.5, probe)


def cmd_wait_parked(args):
    """Waits until every forklift of the scenario is idle on its start node
    (its home), as at the start of a run."""
    with open(args.scenario, encoding="utf-8") as f:
        homes = {forklift["id"]: forklift["start"] for forklift in json.load(f)["forklifts"]}

    def probe():
        fleet = {f.get("id"): f for f in request("GET", f"{args.gateway}/v1/fleet").get("forklifts", [])}
        away = [f"{i} {fleet.get(i, {}).get('state', 'unknown')} at {fleet.get(i, {}).get('lastNode')}"
                for i, home in homes.items()
                if fleet.get(i, {}).get("state") != "FORKLIFT_STATE_IDLE" or fleet[i].get("lastNode") != home]
        if away:
            raise CheckFailed(f"not parked at home: {', '.join(away)}")
        return True

    poll("the fleet parked at home", args.timeout, 0.2, probe)
    print(f"{len(homes)} forklifts idle at home: {' '.join(f'{i}@{n}' for i, n in homes.items())}")


def cmd_wait_in_progress(args):
    """Prints "ORDER FORKLIFT" of the first of the orders to go in progress."""
    ids = read_ids(args.ids_file)

    def probe():
        orders = orders_by_id(args.gateway)
        for i in ids:
            order = orders.get(i, {})
            if order.get("state") == "ORDER_STATE_IN_PROGRESS" and order.get("forkliftId"):
                return f"{i} {order['forkliftId']}"
        raise CheckFailed("none in progress")

    print(poll("an order in progress", args.timeout, 0.1, probe))


def cmd_check_reassigned(args):
    """The order was taken from the killed forklift, queued again and done by
    another; no order is left with the killed forklift, which is out of
    service."""
    orders = orders_by_id(args.gateway)
    order = orders.get(args.order)
    if order is None:
        raise CheckFailed(f"order {args.order} unknown to the gateway")
    states = [e.get("state", "") for e in order.get("history", [])]
    if order.get("state") != DONE:
        raise CheckFailed(f"order {args.order} is {order.get('state')}, not done")
    if order.get("forkliftId") == args.victim:
        raise CheckFailed(f"order {args.order} was done by the killed forklift {args.victim}")
    if states.count("ORDER_STATE_QUEUED") < 2:
        raise CheckFailed(f"order {args.order} was never queued again: history {states}")
    stuck = [i for i, o in orders.items() if o.get("forkliftId") == args.victim and o.get("state") not in FINAL]
    if stuck:
        raise CheckFailed(f"orders still with the killed forklift {args.victim}: {' '.join(stuck)}")
    fleet = request("GET", f"{args.gateway}/v1/fleet").get("forklifts", [])
    out = sorted(f.get("id") for f in fleet if f.get("state") == "FORKLIFT_STATE_OUT_OF_SERVICE")
    if args.victim not in out:
        raise CheckFailed(f"the killed forklift {args.victim} is not out of service (out of service: {out})")
    print(f"order {args.order}: {' -> '.join(s.replace('ORDER_STATE_', '') for s in states)}, "
          f"done by {order['forkliftId']} instead of {args.victim}; out of service: {' '.join(out)}")


def cmd_wait_back(args):
    """Waits until --forklift is listed in service again (idle) with no wreck
    of its own: it came back through a new Hello after its process restarted."""
    def probe():
        fleet = {f.get("id"): f for f in request("GET", f"{args.gateway}/v1/fleet").get("forklifts", [])}
        state = fleet.get(args.forklift, {}).get("state", "unknown")
        if state != "FORKLIFT_STATE_IDLE":
            raise CheckFailed(f"{args.forklift} is {state}")
        left = [i for i, forklift in wrecks(args.gateway).items() if forklift == args.forklift]
        if left:
            raise CheckFailed(f"{args.forklift} is idle but its wreck {' '.join(left)} is still listed")
        return fleet[args.forklift].get("lastNode", "?")

    node = poll(f"{args.forklift} back in service", args.timeout, 0.2, probe)
    print(f"{args.forklift} back in service, idle at {node}, no wreck of it listed")


def cmd_targets(args):
    """Waits until Prometheus has exactly --expect active targets, all up."""
    def probe():
        targets = request("GET", f"{args.prometheus}/api/v1/targets?state=active")["data"]["activeTargets"]
        summary = ", ".join(f"{t['labels'].get('job')}/{t['labels'].get('instance')}={t['health']}"
                            for t in targets)
        if len(targets) != args.expect or any(t["health"] != "up" for t in targets):
            raise CheckFailed(f"{len(targets)} targets: {summary}")
        return summary

    summary = poll(f"{args.expect} Prometheus targets up", args.timeout, 1, probe)
    print(f"{args.expect} targets up: {summary}")


def cmd_query(args):
    """Waits until an instant query through Prometheus's HTTP API gives one
    sample equal to --equals (or at least --at-least)."""
    url = f"{args.prometheus}/api/v1/query?{urllib.parse.urlencode({'query': args.expr})}"

    def probe():
        result = request("GET", url)["data"]["result"]
        if len(result) != 1:
            raise CheckFailed(f"{args.expr}: {len(result)} samples: {result}")
        value = float(result[0]["value"][1])
        ok = value == args.equals if args.equals is not None else value >= args.at_least
        if not ok:
            raise CheckFailed(f"{args.expr} = {value:g}")
        return value

    value = poll(f"{args.expr} {'==' if args.equals is not None else '>='} "
                 f"{args.equals if args.equals is not None else args.at_least:g}", args.timeout, 1, probe)
    print(f"prometheus: {args.expr} = {value:g}")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, func, help_text, gateway=False, prometheus=False, ids=False, timeout=None):
        p = sub.add_parser(name, help=help_text, description=help_text)
        if gateway:
            p.add_argument("--gateway", required=True, help="gateway REST base URL, http://HOST:PORT")
        if prometheus:
            p.add_argument("--prometheus", required=True, help="Prometheus base URL, http://HOST:PORT")
        if ids:
            p.add_argument("--ids-file", required=True, help="file of order ids, one a line")
        if timeout is not None:
            p.add_argument("--timeout", type=float, default=timeout, help="seconds (default %(default)s)")
        p.set_defaults(func=func)
        return p

    p = add("submit", cmd_submit, "submit every task of a scenario as an order; write the order ids",
            gateway=True, ids=True)
    p.add_argument("--scenario", required=True, help="task file, e.g. sim/scenarios/paper-orders.json")
    p.add_argument("--prefix", required=True, help="request id prefix (ids are PREFIX-<task id>)")
    p = add("wait-done", cmd_wait_done, "wait until every listed order is done", gateway=True, ids=True, timeout=300)
    p.add_argument("--tow-wrecks-after", type=float, metavar="S",
                   help="meanwhile clear every wreck S seconds after it is first listed, as an operator")
    p = add("wait-wreck", cmd_wait_wreck, "wait until the fleet monitor lists the wreck of a killed forklift",
            gateway=True, timeout=60)
    p.add_argument("--victim", required=True, help="id of the killed forklift")
    p = add("wait-parked", cmd_wait_parked, "wait until every forklift of a scenario is idle at its start node",
            gateway=True, timeout=120)
    p.add_argument("--scenario", required=True, help="task file whose forklifts' start nodes are their homes")
    add("wait-in-progress", cmd_wait_in_progress, "print 'ORDER FORKLIFT' of the first listed order in progress",
        gateway=True, ids=True, timeout=120)
    p = add("check-reassigned", cmd_check_reassigned, "check an order of a killed forklift was done by another",
            gateway=True)
    p.add_argument("--order", required=True)
    p.add_argument("--victim", required=True, help="id of the killed forklift")
    p = add("wait-back", cmd_wait_back, "wait until a forklift is in service (idle) again, its wreck gone",
            gateway=True, timeout=60)
    p.add_argument("--forklift", required=True)
    p = add("targets", cmd_targets, "wait until exactly N Prometheus targets are active and up",
            prometheus=True, timeout=90)
    p.add_argument("--expect", type=int, required=True)
    p = add("query", cmd_query, "wait until a PromQL instant query has the expected value",
            prometheus=True, timeout=60)
    p.add_argument("--expr", required=True)
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--equals", type=float)
    group.add_argument("--at-least", type=float)

    args = parser.parse_args()
    try:
        args.func(args)
    except CheckFailed as error:
        print(f"e2e_client {args.command}: FAILED: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
