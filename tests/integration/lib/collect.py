#!/usr/bin/python3
"""A real ZeroMQ subscriber for the tests: collect gearwatchd's messages as JSON lines.

  collect.py ENDPOINT OUT.jsonl [--timeout S] [--until-final] [--ready FILE]
             [--server-key FILE --client-key FILE]
Each line of OUT is {"topic": TOPIC, "recv_s": monotonic seconds, "msg": {...}}. --ready
touches FILE once the subscription is sent, so a test can start the daemon after it.
Exits 0 after the final status message (--until-final) or the timeout, 1 on a malformed
message (a multipart message that is not [topic, JSON]). --server-key / --client-key make it a
CURVE client (files of `gearwatch keygen`, read by tools/examples/python/alarms.py's loader)."""
import argparse
import json
import os
import sys
import time

import zmq

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..",
                                "tools", "examples", "python"))
from alarms import curve_keys  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("out")
    ap.add_argument("--timeout", type=float, default=30)
    ap.add_argument("--until-final", action="store_true")
    ap.add_argument("--ready")
    ap.add_argument("--server-key")
    ap.add_argument("--client-key")
    o = ap.parse_args()
    ctx = zmq.Context()
    s = ctx.socket(zmq.SUB)
    if o.server_key:
        s.curve_serverkey, s.curve_publickey, s.curve_secretkey = curve_keys(o.server_key,
                                                                            o.client_key)
    s.setsockopt(zmq.SUBSCRIBE, b"")
    s.setsockopt(zmq.LINGER, 0)
    s.connect(o.endpoint)
    if o.ready:
        open(o.ready, "w").close()
    end = time.monotonic() + o.timeout
    status = 0
    with open(o.out, "w") as f:
        while time.monotonic() < end:
            if not s.poll(100):
                continue
            parts = s.recv_multipart()
            if len(parts) != 2:
                print("collect: %d parts" % len(parts), file=sys.stderr)
                status = 1
                break
            topic = parts[0].decode()
            msg = json.loads(parts[1])
            f.write(json.dumps({"topic": topic, "recv_s": time.monotonic(), "msg": msg}) + "\n")
            f.flush()
            if o.until_final and msg.get("final"):
                break
    s.close()
    ctx.term()
    return status


if __name__ == "__main__":
    sys.exit(main())
