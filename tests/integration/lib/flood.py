#!/usr/bin/python3
"""A hostile neighbour of gearwatchd's publisher, for the flood tests: everything a stranger
on the same host (or a plant network without CURVE) can do to an open ZeroMQ port.

  flood.py tcp://127.0.0.1:PORT [--subs N] [--sub-len L] [--garbage N] [--idle N]
           [--peers N] [--stuck] [--hold S] [--seed N] [--ready FILE]
--subs: one XSUB peer sends N subscriptions of 1..L random bytes (default 300) and keeps
its connection; --garbage: N TCP connections that send random bytes instead of a ZMTP
greeting; --idle: N TCP connections that send nothing; --peers: N TCP connections that
complete a ZMTP 3.0 handshake as a SUB (NULL mechanism, one descriptor each, unlike a
libzmq socket) and then subscribe to nothing, so that they stay; --stuck: a SUB that subscribes to
everything with a receive queue of one message and never reads. All stay open for --hold
seconds (default 10), then close. --ready FILE is touched once the flood has been sent.
Prints what it did, as one JSON line."""
import argparse
import json
import random
import socket
import sys
import time

import zmq


def zmtp_sub_handshake():
    """What a ZMTP 3.0 SUB sends first (RFC 23): the greeting, then a READY command."""
    greeting = (b"\xff" + bytes(8) + b"\x7f" + bytes([3, 0]) + b"NULL".ljust(20, b"\0") +
                b"\0" + bytes(31))
    name, value = b"Socket-Type", b"SUB"
    body = b"\x05READY" + bytes([len(name)]) + name + len(value).to_bytes(4, "big") + value
    return greeting + bytes([0x04, len(body)]) + body


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("--subs", type=int, default=0)
    ap.add_argument("--sub-len", type=int, default=300)
    ap.add_argument("--garbage", type=int, default=0)
    ap.add_argument("--idle", type=int, default=0)
    ap.add_argument("--peers", type=int, default=0)
    ap.add_argument("--stuck", action="store_true")
    ap.add_argument("--hold", type=float, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ready")
    o = ap.parse_args()
    if not o.endpoint.startswith("tcp://"):
        sys.exit("flood.py: a tcp:// endpoint is needed for the raw connections")
    host, port = o.endpoint[6:].rsplit(":", 1)
    rnd = random.Random(o.seed)
    ctx = zmq.Context()
    keep = []
    done = {"subs": 0, "garbage": 0, "idle": 0, "peers": 0, "refused_connections": 0}

    if o.subs:
        x = ctx.socket(zmq.XSUB)
        x.setsockopt(zmq.LINGER, 0)
        x.setsockopt(zmq.SNDHWM, 0)
        x.connect(o.endpoint)
        for _ in range(o.subs):
            n = rnd.randint(1, o.sub_len)
            x.send(b"\x01" + rnd.randbytes(n))
            done["subs"] += 1
        keep.append(x)
    hello = zmtp_sub_handshake()
    for kind, count in (("garbage", o.garbage), ("idle", o.idle), ("peers", o.peers)):
        for _ in range(count):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.settimeout(2)
            try:
                s.connect((host, int(port)))
                if kind == "garbage":
                    s.send(rnd.randbytes(rnd.randint(1, 512)))
                elif kind == "peers":
                    s.sendall(hello)
                done[kind] += 1
                keep.append(s)
            except OSError:
                done["refused_connections"] += 1
                s.close()
    if o.stuck:
        st = ctx.socket(zmq.SUB)
        st.setsockopt(zmq.RCVHWM, 1)
        st.setsockopt(zmq.RCVBUF, 4096)
        st.setsockopt(zmq.LINGER, 0)
        st.setsockopt(zmq.SUBSCRIBE, b"")
        st.connect(o.endpoint)
        keep.append(st)
        done["stuck"] = 1
    if o.ready:
        open(o.ready, "w").close()
    time.sleep(o.hold)
    for k in keep:
        k.close()
    ctx.term()
    print(json.dumps(done))
    return 0


if __name__ == "__main__":
    sys.exit(main())
