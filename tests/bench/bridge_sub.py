#!/usr/bin/python3
"""The bridge benchmark's MQTT subscriber (paho): counts what arrives on
gearwatch/bench/+/+ per kind, checks the levels seq of every machine (gaps = lost,
repeats = duplicated) and the end-to-end latency of the levels (arrival minus the message's
wall_time_ms: publisher -> ZeroMQ -> bridge -> spool -> broker -> here).

  bridge_sub.py PORT READY_FILE STOP_FILE  -> one JSON line of figures at the end
"""
import json
import os
import sys
import time

import paho.mqtt.client as mqtt


def main():
    port, ready, stop = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    counts, last, lost, dup, lat = {}, {}, [0], [0], []

    def on_connect(c, u, f, rc):
        c.subscribe("gearwatch/bench/+/+", 1)

    def on_subscribe(c, u, mid, g):
        open(ready, "w").close()

    def on_message(c, u, msg):
        kind = msg.topic.rsplit("/", 1)[1]
        counts[kind] = counts.get(kind, 0) + 1
        if kind != "levels":
            return
        m = json.loads(msg.payload)
        lat.append(time.time() * 1000 - m["wall_time_ms"])
        prev = last.get(m["machine"], -1)
        if m["seq"] > prev + 1:
            lost[0] += m["seq"] - prev - 1
        elif m["seq"] <= prev:
            dup[0] += 1
        last[m["machine"]] = max(prev, m["seq"])

    c = mqtt.Client(client_id="bench-sub", clean_session=True)
    c.on_connect, c.on_subscribe, c.on_message = on_connect, on_subscribe, on_message
    c.max_inflight_messages_set(1000)
    c.connect("127.0.0.1", port, 30)
    c.loop_start()
    while not os.path.exists(stop):
        time.sleep(0.05)
    c.loop_stop()
    lat.sort()
    q = lambda p: round(lat[min(len(lat) - 1, int(p * len(lat)))], 1) if lat else None
    print(json.dumps({"counts": counts, "machines": len(last), "lost": lost[0], "dup": dup[0],
                      "lat_p50": q(0.5), "lat_p99": q(0.99), "lat_max": q(1.0)}))


if __name__ == "__main__":
    main()
