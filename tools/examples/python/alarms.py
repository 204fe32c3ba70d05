#!/usr/bin/python3
"""Print the alarms gearwatchd publishes: a minimal dashboard client in Python.

    /usr/bin/python3 alarms.py [ENDPOINT] [--machine NAME] [--count N] [--timeout S]

ENDPOINT defaults to tcp://127.0.0.1:5790 (the shipped [publish] endpoint). Every message is
two frames, [topic, JSON]; the topics are alarm.<machine>, features.<machine>,
levels.<machine> and status.<machine> (gearwatch-messages(7)). One line per alarm message:

    2026-12-14T23:40:00.123Z rig1 danger (was ok) ring_a.kurtosis=7.1 [alert 4, danger 6]
    2026-12-14T23:40:16.500Z rig1 danger planet spall sev 1.01 [0.885-1.02] conf 0.52

Encrypted publishing (docs/user-guide.md, Encrypted publishing): --server-key FILE (the daemon's .pub
from `gearwatch keygen`) and --client-key FILE (this client's .key, whose public key the
daemon's curve_allowed_clients lists), or the environment variables GEARWATCH_SERVER_KEY and
GEARWATCH_CLIENT_KEY. A client whose key the daemon does not list receives nothing.

A jump in "seq" means this subscriber lost messages (its queue overflowed); the line says so.
Needs python3-zmq (Debian), hence /usr/bin/python3 rather than any python3 on PATH.
"""
import argparse
import json
import os
import sys

import zmq


def read_key_file(path):
    """The keys of a gearwatch keygen file (common/net/zapauth.h): {"public": .., "secret": ..}
    as bytes in Z85. '#' starts a comment only at the start of a line (it is Z85 too)."""
    keys, metadata = {}, False
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            if line in ("curve", "metadata"):          # czmq's zcert layout
                metadata = line == "metadata"
                continue
            name, eq, value = line.partition("=")
            if eq and name.strip() in ("public-key", "secret-key"):
                keys[name.strip()[:6]] = value.strip().strip('"').encode()
                metadata = False
            elif not metadata and "public" not in keys:  # a .pub line; '=' is Z85 too
                keys["public"] = line.split()[0].strip('"').encode()
    for k in keys.values():
        if len(k) != 40:
            raise ValueError("%s: a key is 40 Z85 characters, got %r" % (path, k.decode()))
    return keys


def curve_keys(server_key, client_key):
    """(server public, client public, client secret) for a CURVE client socket."""
    if not server_key or not client_key:
        raise ValueError("CURVE needs both the server key and the client key files")
    server, client = read_key_file(server_key), read_key_file(client_key)
    if "public" not in server or "secret" not in client:
        raise ValueError("%s: no public key, or %s: no secret-key line" % (server_key,
                                                                          client_key))
    public = client.get("public") or zmq.curve_public(client["secret"])
    return server["public"], public, client["secret"]


def g3(x):
    """%.3g, as gearwatch prints severities."""
    return "%.3g" % x


def describe_fault(f):
    """A fault of the diagnosis as gearwatch diagnose and top print it (gearwatch-messages(7),
    the fault object): severity in the seed's units with its interval, or unknown with the
    rise in dB over the baseline; confidence 0..1."""
    conf = f.get("confidence") or 0
    if f.get("severity") is None:
        return "%s %s sev unknown (+%.1f dB) conf %.2f" % (
            f.get("component"), f.get("kind"), f.get("rise_db") or 0, conf)
    high = f.get("severity_high")
    return "%s %s sev %s [%s-%s] conf %.2f" % (
        f.get("component"), f.get("kind"), g3(f["severity"]), g3(f.get("severity_low") or 0),
        "" if high is None else g3(high), conf)


def describe(msg):
    rules = []
    for r in msg.get("rules", []):
        if r.get("level") in ("alert", "danger"):
            unit = " dB over baseline" if r.get("over_baseline") else ""
            rules.append("%s=%.4g%s [alert %g, danger %g]" % (
                r.get("feature"), r.get("value"), unit, r.get("alert"), r.get("danger")))
    rules += [describe_fault(f) for f in msg.get("faults", [])]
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
    ap.add_argument("--server-key", default=os.environ.get("GEARWATCH_SERVER_KEY"),
                    help="the daemon's public key file (encrypted publishing)")
    ap.add_argument("--client-key", default=os.environ.get("GEARWATCH_CLIENT_KEY"),
                    help="this client's key pair file (.key)")
    args = ap.parse_args()

    sock = zmq.Context.instance().socket(zmq.SUB)
    if args.server_key or args.client_key:
        try:
            keys = curve_keys(args.server_key, args.client_key)
        except (OSError, ValueError) as e:
            print("alarms.py: %s" % e, file=sys.stderr)
            return 2
        sock.curve_serverkey, sock.curve_publickey, sock.curve_secretkey = keys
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
