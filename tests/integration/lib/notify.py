#!/usr/bin/python3
"""A test NOTIFY_SOCKET: receive sd_notify datagrams, write "SECONDS<TAB>ASSIGNMENT" lines
(one per assignment, seconds since the socket was bound) until STOPPING=1 or the timeout.
  notify.py SOCKET OUT [--timeout S]"""
import argparse
import os
import socket
import sys
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("out")
    ap.add_argument("--timeout", type=float, default=30)
    o = ap.parse_args()
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(o.path)
    t0 = time.monotonic()
    s.settimeout(0.1)
    with open(o.out, "w") as f:
        while time.monotonic() - t0 < o.timeout:
            try:
                data = s.recv(4096)
            except socket.timeout:
                continue
            t = time.monotonic() - t0
            stop = False
            for a in data.decode().split("\n"):
                if a:
                    f.write("%.3f\t%s\n" % (t, a))
                    stop |= a == "STOPPING=1"
            f.flush()
            if stop:
                break
    s.close()
    os.unlink(o.path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
