#!/usr/bin/python3
"""A `candump -l` log of a recording as a CAN sender would put it on the bus, in the frame
mapping of common/io/can_decode.h: CAN FD accel frames (0x100: sequence byte, 15 sample frames
of 2 x int16 little endian, lsb 10/32768 V) and tacho pulse frames (0x101: sequence, accel
sequence, sample index, uint16 fraction) for every rising 2.5 V crossing of channel 2.

  gen_candump.py IN.wav OUT.log [--drop FIRST:COUNT] [--unknown EVERY] [--errors N]
                 [--busoff N] [--classic-tacho] [--bad-line LINENO]
--drop leaves out COUNT accel frames from FIRST on (lost frames); --unknown adds a frame of
id 0x7A0 after every EVERY accel frames; --errors / --busoff add error frames (CAN_ERR_CRTL,
CAN_ERR_BUSOFF) spread over the log; --bad-line replaces that line by a malformed one."""
import argparse
import sys

import numpy as np
import scipy.io.wavfile as wavfile

PER = 15  # sample frames per CAN FD frame: (64 - 1) // (2 channels * 2 bytes)
LSB = 10.0 / 32768


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("wav")
    ap.add_argument("out")
    ap.add_argument("--drop", default="")
    ap.add_argument("--unknown", type=int, default=0)
    ap.add_argument("--errors", type=int, default=0)
    ap.add_argument("--busoff", type=int, default=0)
    ap.add_argument("--bad-line", type=int, default=0)
    o = ap.parse_args()
    rate, x = wavfile.read(o.wav)
    drop = set()
    if o.drop:
        first, count = map(int, o.drop.split(":"))
        drop = set(range(first, first + count))
    counts = np.clip(np.round(x[:, :2] / LSB), -32768, 32767).astype("<i2")
    tacho = x[:, 2]
    edges = np.nonzero((tacho[:-1] < 2.5) & (tacho[1:] >= 2.5))[0]
    n_frames = len(counts) // PER
    errors = sorted(set(np.linspace(1, n_frames - 2, o.errors, dtype=int))) if o.errors else []
    busoffs = sorted(set(np.linspace(2, n_frames - 3, o.busoff, dtype=int))) if o.busoff else []
    lines = []
    e = 0
    tseq = 0
    for k in range(n_frames):
        t = k * PER / rate
        seq = k & 0xFF
        if k not in drop:
            data = bytes([seq]) + counts[k * PER:(k + 1) * PER].tobytes()
            data += bytes(64 - len(data))
            lines.append("(%.6f) can0 100##1%s" % (1e9 + t, data.hex().upper()))
        # pulses whose edge falls in this frame, sent after it
        while e < len(edges) and edges[e] < (k + 1) * PER:
            i = edges[e]
            a, b = tacho[i], tacho[i + 1]
            frac = (2.5 - a) / (b - a)
            f16 = min(int(round(frac * 65536)), 65535)
            if k not in drop:
                payload = bytes([tseq & 0xFF, seq, i - k * PER, f16 & 0xFF, f16 >> 8])
                lines.append("(%.6f) can0 101#%s" % (1e9 + t, payload.hex().upper()))
            tseq += 1
            e += 1
        if o.unknown and k % o.unknown == 0:
            lines.append("(%.6f) can0 7A0#0102" % (1e9 + t))
        if k in errors:
            lines.append("(%.6f) can0 20000004#0004000000000000" % (1e9 + t))
        if k in busoffs:
            lines.append("(%.6f) can0 20000040#0000000000000000" % (1e9 + t))
    if o.bad_line:
        lines[o.bad_line - 1] = "(1000000000.5) can0 100#XYZ"
    with open(o.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
