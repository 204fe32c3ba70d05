#!/usr/bin/python3
"""A test publisher speaking gearwatchd's protocol for the bridge benchmark: an XPUB socket
bound to ENDPOINT sending [topic, JSON] for N machines (rig0000 ...), each with a levels and a
status message every second and a features message every 5 s, spread evenly over the second
(the machines' daemons are not in step), with the common header (schema, topic, machine, seq
per topic, wall_time, wall_time_ms) and bodies the size of the daemon's.

  bridge_pub.py ENDPOINT N SECONDS [--wait S]
Waits up to --wait seconds for a subscriber, then publishes for SECONDS; prints one JSON line
{"sent": {"levels": n, ...}} at the end.
"""
import json
import sys
import time

import zmq


def header(topic, machine, seq):
    now = time.time()
    return {"schema": 1, "topic": topic, "machine": machine, "seq": seq,
            "wall_time": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(now)) + ".%03dZ" % int(now * 1000 % 1000),
            "wall_time_ms": int(now * 1000)}


def main():
    ep, n, secs = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    wait = float(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[4] == "--wait" else 10
    ctx = zmq.Context()
    s = ctx.socket(zmq.XPUB)
    s.setsockopt(zmq.SNDHWM, 1000000)
    s.bind(ep)
    if s.poll(int(wait * 1000)):
        s.recv()
    time.sleep(0.2)
    machines = ["rig%04d" % i for i in range(n)]
    seq = {k: [0] * n for k in ("levels", "status", "features")}
    sensors = ("ring_a", "ring_b", "carrier")
    t0 = time.monotonic()
    k = 0
    sent = {"levels": 0, "status": 0, "features": 0}
    while True:
        # event k: machine k % n in second k // n
        t = t0 + k / n
        if t - t0 >= secs:
            break
        d = t - time.monotonic()
        if d > 0:
            time.sleep(d)
        i, sec = k % n, k // n
        m = machines[i]
        lv = {"stream_time_s": sec + 1.0, "interval_s": 1.0, "frames": 51200, "rpm": 890.0 + i % 7,
              "operating_state": "steady", "latency_ms": 12.3, "alarm_state": "ok",
              "levels": {"%s.%s" % (x, y): 1.0 + j for j, (x, y) in enumerate(
                  (x, y) for x in sensors for y in ("rms", "peak", "crest", "kurtosis", "velocity_rms"))}}
        kinds = [("levels", lv), ("status", {"stream_time_s": sec + 1.0, "state": "running",
                                             "rpm": 890.0, "alarm_state": "ok",
                                             "source": {"frames": 51200 * (sec + 1), "gaps": 0, "lost_frames": 0}})]
        if sec % 5 == 0:
            kinds.append(("features", {"block": {"index": sec // 5}, "rpm": {"mean": 890.0, "min": 889.0, "max": 891.0},
                                       "alarm_state": "ok", "latency_ms": 40.0,
                                       "features": {"%s.f%02d" % (x, j): 0.5 * j for x in sensors for j in range(40)}}))
        for kind, body in kinds:
            topic = "%s.%s" % (kind, m)
            msg = dict(body, **header(topic, m, seq[kind][i]))
            seq[kind][i] += 1
            s.send_multipart([topic.encode(), json.dumps(msg).encode()])
            sent[kind] += 1
        k += 1
    time.sleep(0.5)
    print(json.dumps({"sent": sent}))


if __name__ == "__main__":
    main()
