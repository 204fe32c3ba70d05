#!/usr/bin/python3
"""An MQTT subscriber for the bridge tests (python3-paho-mqtt): every message it gets as one
JSON line {"topic", "payload" (text), "retain", "qos", "t" (wall time, s)} in OUT, flushed
at once; it reconnects by itself when the broker goes away and comes back.

  mqtt_sub.py HOST PORT OUT --topic FILTER [--client-id ID] [--persistent] [--ready FILE]
              [--stop FILE] [--timeout S] [--count N] [--cafile CA]
              [--username U --password P]

--persistent: a session the broker keeps while this client is away (clean session off, QoS
1), so that what was published meanwhile is delivered on return. --ready: written once the
subscription is acknowledged. Ends when --stop exists, after --timeout seconds or --count
messages.
"""
import argparse
import json
import os
import sys
import time

import paho.mqtt.client as mqtt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("host")
    ap.add_argument("port", type=int)
    ap.add_argument("out")
    ap.add_argument("--topic", action="append", required=True)
    ap.add_argument("--client-id", default="")
    ap.add_argument("--persistent", action="store_true")
    ap.add_argument("--ready")
    ap.add_argument("--stop")
    ap.add_argument("--timeout", type=float, default=60)
    ap.add_argument("--count", type=int, default=0)
    ap.add_argument("--cafile")
    ap.add_argument("--username")
    ap.add_argument("--password")
    a = ap.parse_args()
    out = open(a.out, "a", buffering=1)
    got = [0]
    c = mqtt.Client(client_id=a.client_id, clean_session=not a.persistent,
                    protocol=mqtt.MQTTv311)
    if a.cafile:
        c.tls_set(ca_certs=a.cafile)
    if a.username:
        c.username_pw_set(a.username, a.password)
    c.reconnect_delay_set(min_delay=0.1, max_delay=0.5)

    def on_connect(client, userdata, flags, rc):
        # a session the broker kept has the subscription (subscribing again would have the
        # retained messages sent again)
        if rc == 0 and not flags.get("session present"):
            client.subscribe([(t, 1) for t in a.topic])

    def on_subscribe(client, userdata, mid, granted):
        if a.ready and not os.path.exists(a.ready):
            open(a.ready, "w").close()

    def on_message(client, userdata, msg):
        out.write(json.dumps({"topic": msg.topic, "payload": msg.payload.decode("utf-8", "replace"),
                              "retain": bool(msg.retain), "qos": msg.qos,
                              "t": time.time()}) + "\n")
        got[0] += 1

    c.on_connect = on_connect
    c.on_subscribe = on_subscribe
    c.on_message = on_message
    end = time.monotonic() + a.timeout
    while True:
        try:
            c.connect(a.host, a.port, keepalive=5)
            break
        except OSError:
            if time.monotonic() > end:
                sys.exit("mqtt_sub.py: no broker at %s:%d" % (a.host, a.port))
            time.sleep(0.1)
    c.loop_start()
    while time.monotonic() < end:
        if a.stop and os.path.exists(a.stop):
            break
        if a.count and got[0] >= a.count:
            break
        time.sleep(0.05)
    c.loop_stop()
    c.disconnect()
    out.close()


if __name__ == "__main__":
    main()
