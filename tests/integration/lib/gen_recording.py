#!/usr/bin/python3
"""Synthetic test recordings for the gearwatchd tests (until `gearwatch simulate` lands).

A ring-mounted accelerometer pair and a 0/5 V once-per-rev tacho at a steady input speed:
mesh harmonics of f_m = Zr f_c (f_c = f_s Zs / (Zs + Zr), docs/theory.md section 2) with
planet-pass modulation (N f_c) and noise; with --fault spall, each mesh of the damaged planet
tooth (every Zp / f_m seconds) adds a decaying 3 kHz ring-down, which drives kurtosis and the
envelope up. Volts are acceleration / 9.80665 * sensitivity.

  gen_recording.py OUT --seconds S [--rate HZ] [--rpm R] [--fault none|spall] [--accels N]
                   [--format float|pcm16|pcm32|raw16|raw32] [--gain-v V] [--no-sidecar]
raw16 / raw32 write headerless interleaved S16_LE / S32_LE for ALSA's file plugin, scaled so
that --gain-v volts is digital full scale (default 10 V). A sidecar OUT.json is written beside
WAV files.
"""
import argparse
import json
import os
import sys

import numpy as np
import scipy.io.wavfile as wavfile

ZS, ZP, ZR, N = 16, 24, 65, 3
SENS = [101.3, 98.68, 99.2, 100.4]  # mV/g, seed Table 1


def signal(seconds, rate, rpm, fault, seed=1, n_accel=2):
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * rate))) / rate
    fs = rpm / 60.0
    fc = fs * ZS / (ZS + ZR)
    fm = ZR * fc
    chans = []
    for k, sens in enumerate(SENS[:n_accel]):
        a = (2.0 * np.sin(2 * np.pi * fm * t + k) + 0.8 * np.sin(2 * np.pi * 2 * fm * t))
        a *= 1 + 0.3 * np.cos(2 * np.pi * N * fc * t + k)
        a += 0.2 * rng.standard_normal(t.size)
        if fault == "spall":
            period = ZP / fm
            for t0 in np.arange(0.05, seconds, period):
                i0 = int(t0 * rate)
                n = min(int(0.02 * rate), t.size - i0)
                tt = np.arange(n) / rate
                a[i0:i0 + n] += 15.0 * np.exp(-300 * tt) * np.sin(2 * np.pi * 3000 * tt)
        chans.append(a / 9.80665 * sens / 1000.0)
    phase = (fs * t) % 1.0
    chans.append(np.where(phase < 0.1, 5.0, 0.0))
    return np.stack(chans, axis=1).astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--rate", type=int, default=25600)
    ap.add_argument("--rpm", type=float, default=890.0)
    ap.add_argument("--fault", choices=["none", "spall"], default="none")
    ap.add_argument("--format", default="float",
                    choices=["float", "pcm16", "pcm32", "raw16", "raw32"])
    ap.add_argument("--gain-v", type=float, default=10.0)
    ap.add_argument("--no-sidecar", action="store_true")
    ap.add_argument("--channels", type=int, default=3, help="pad with silent channels")
    ap.add_argument("--accels", type=int, default=2, choices=[1, 2, 3, 4],
                    help="accelerometer channels before the tacho")
    o = ap.parse_args()
    x = signal(o.seconds, o.rate, o.rpm, o.fault, n_accel=o.accels)
    if o.channels > x.shape[1]:
        x = np.hstack([x, np.zeros((x.shape[0], o.channels - x.shape[1]), np.float32)])
    if o.format == "float":
        wavfile.write(o.out, o.rate, x)
    elif o.format in ("pcm16", "raw16"):
        y = np.clip(np.round(x / o.gain_v * 32767), -32768, 32767).astype("<i2")
        y.tofile(o.out) if o.format == "raw16" else wavfile.write(o.out, o.rate, y)
    else:
        y = np.clip(np.round(x / o.gain_v * 2147483647.0), -2**31, 2**31 - 1).astype("<i4")
        y.tofile(o.out) if o.format == "raw32" else wavfile.write(o.out, o.rate, y)
    if not o.no_sidecar and not o.format.startswith("raw"):
        side = {"rate": o.rate, "condition": "spall" if o.fault == "spall" else "healthy",
                "profile": "steady:%g" % o.rpm, "channels": [
                    {"name": "ring_" + "abcd"[k], "kind": "accel",
                     "sensitivity_mv_per_g": SENS[k], "angle_deg": 90 * k}
                    for k in range(o.accels)] + [
                    {"name": "tacho", "kind": "tacho", "pulses_per_rev": 1, "shaft": "input",
                     "threshold_v": 2.5}]}
        side["channels"] += [{"name": "spare%d" % i, "kind": "other"}
                             for i in range(o.accels + 1, o.channels)]
        with open(os.path.splitext(o.out)[0] + ".json", "w") as f:
            json.dump(side, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
