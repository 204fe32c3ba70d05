#!/usr/bin/python3
"""Print the alarms gearwatchd publishes: a minimal dashboard client in Python.

    /usr/bin/python3 alarms.py [ENDPOINT] [--machine NAME] [--count N] [--timeout S]

ENDPOINT defaults to tcp://127.0.0.1:5790 (the shipped [publish] endpoint). Every message is
two frames, [topic, JSON]; the topics are alarm.<machine>, features.<machine> and
status.<machine> (README "gearwatchd"). One line per alarm message:

    2026-12-14T23:40:00.123Z rig1 danger (was ok) ring_a.kurtosis=7.1 [alert 4, danger 6]

A jump in "seq" means this subscriber lost messages (its queue overflowed); the line says so.
Needs python3-zmq (Debian), hence /usr/bin/python3 rather than any python3 on PATH.
"""
import argparse
import json
import sys

import zmq


def describe(msg):
    rules = []
    for r in msg.get("rules", []):
        if r.get("level") in ("alert", "danger"):
            unit = " dB over baseline" if r.get("over_baseline") else ""
            rules.append("%s=%.4g%s [alert %g, danger %g]" % (
                r.get("feature"), r.get("value"), unit, r.get("alert"), r.get("danger")))
    change = "" if not msg.get("change") else " (was %s)" % msg.get("previous")
    return "%s %s %s%s %s" % (msg.get("wall_time"), msg.get("machine"), msg.get("state"),
                              change, "; ".join(rules) or "-")


def main():
    ap = argparse.ArgumentParser(description="print gearwatchd alarms")
    ap.add_argument("endpoint", nargs="?", default="tcp://127.0.0.1:5790")
    ap.add_argument("--machine", default="", help="only this machine (default: all)")
    ap.add_argument("--count", type=int, default=0, help="exit after N alarm messages")
    ap.add_argument("--timeout", type=float, default=0, help="exit after S seconds")
    ap.add_argument("--changes", action="store_true",
                    help="only state changes, not the periodic repeats")
    args = ap.parse_args()

    sock = zmq.Context.instance().socket(zmq.SUB)
    sock.connect(args.endpoint)
    sock.setsockopt_string(zmq.SUBSCRIBE, "alarm." + args.machine)
    poller = zmq.Poller()
    poller.register(sock, zmq.POLLIN)
    last_seq, seen = {}, 0
    timeout_ms = int(args.timeout * 1000) if args.timeout > 0 else None
    while True:
        if not poller.poll(timeout_ms):
            print("no alarm message within %g s" % args.timeout, file=sys.stderr)
            return 1 if seen == 0 else 0
        topic, body = sock.recv_multipart()[:2]
        msg = json.loads(body)
        t, seq = topic.decode(), msg.get("seq", 0)
        if t in last_seq and seq > last_seq[t] + 1:
            print("lost %d message(s) on %s" % (seq - last_seq[t] - 1, t), flush=True)
        last_seq[t] = seq
        if args.changes and not msg.get("change"):
            continue
        print(describe(msg), flush=True)
        seen += 1
        if args.count and seen >= args.count:
            return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
