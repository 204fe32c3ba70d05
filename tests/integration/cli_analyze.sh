#!/bin/sh
# gearwatch analyze end to end on a run-up recording written by numpy/scipy (float WAV and a
# sidecar JSON): order CSV, order map CSV and JSON checked by an independent reader.
set -eu
gw="${GW_BUILD:-build}/gearwatch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. tests/integration/lib/conf.sh

# Run-up 200 -> 1000 rpm over 40 s at 25.6 kHz: mesh line 65 (1.5 m/s^2) with 20 % AM at the
# planet-pass order, a line at the sun fault order 12.1875 (0.3 m/s^2); tacho 1/rev on the input.
/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
import numpy as np
import scipy.io.wavfile as wav
d = sys.argv[1]
fs, dur = 25600, 40.0
t = np.arange(int(fs * dur)) / fs
th = (200 * t + 0.5 * 800 / dur * t * t) / 60
tc = th * 16 / 81
a = 1.5 * (1 + 0.2 * np.cos(2 * np.pi * 3 * tc)) * np.sin(2 * np.pi * 65 * tc) \
    + 0.3 * np.sin(2 * np.pi * 12.1875 * tc + 1)
volts = a * 0.1 / 9.80665
tacho = 2.5 + 2.5 * np.clip(3 * np.sin(2 * np.pi * th), -1, 1)
wav.write(f"{d}/runup.wav", fs, np.stack([volts, tacho], 1).astype(np.float32))
json.dump({"rate": fs, "condition": "healthy", "profile": "ramp:200:1000",
           "channels": [{"name": "ring_a", "kind": "accel", "sensitivity_mv_per_g": 100},
                        {"name": "tacho", "kind": "tacho", "pulses_per_rev": 1,
                         "shaft": "input", "threshold_v": 2.5}]},
          open(f"{d}/runup.json", "w"))
PY

# whole blocks through the sweep (no sweep blocks): the line amplitudes below need the
# 1/48-order bins of the whole block
cp etc/gearwatch.conf "$tmp/whole.conf"
conf_set "$tmp/whole.conf" analysis sweep_blocks false
"$gw" analyze "$tmp/runup.wav" --config "$tmp/whole.conf" --json --orders "$tmp/o.csv" --map "$tmp/m.csv" > "$tmp/a.json" \
	|| fail "analyze exited $?"
/usr/bin/python3 - "$tmp" <<'PY'
import csv, json, sys
d = sys.argv[1]
j = json.load(open(f"{d}/a.json"))
for k in ("file", "rpm", "tacho", "order_lines", "features", "accelerometers", "blocks"):
    assert k in j, k
assert j["blocks"] >= 1, j["blocks"]
assert j["rpm"]["min"] < 450 and j["rpm"]["max"] > 700, j["rpm"]
assert j["tacho"]["missing"] == 0 and j["tacho"]["extra"] == 0, j["tacho"]
assert j["channel_map"].endswith("runup.json"), j["channel_map"]
rows = list(csv.reader(open(f"{d}/o.csv")))
assert rows[0] == ["order", "amplitude"], rows[0]
o = [(float(a), float(b)) for a, b in rows[1:]]
top = max(o, key=lambda r: r[1])
assert abs(top[0] - 65) < 0.01 and abs(top[1] - 1.5) < 0.015, top
near = lambda x: max((r for r in o if abs(r[0] - x) < 0.03), key=lambda r: r[1])
assert abs(near(12.1875)[1] - 0.3) < 0.003, near(12.1875)
assert abs(near(62)[1] - 0.15) < 0.002 and abs(near(68)[1] - 0.15) < 0.002
m = list(csv.reader(open(f"{d}/m.csv")))
assert m[0] == ["rpm", "order", "amplitude"], m[0]
rpms = sorted({float(r[0]) for r in m[1:]})
assert len(rpms) > 5 and rpms[0] < 300 and rpms[-1] > 900, rpms[:3] + rpms[-3:]
f = j["features"]
assert abs(f["ring_a.sb_ring_db"] - (-16.99)) < 0.2, f["ring_a.sb_ring_db"]
PY

# the same run-up as 16-bit PCM with 8 V at digital full scale: read as volts through
# [source] full_scale_v, like the replay source, so the same lines come out
/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
import numpy as np
import scipy.io.wavfile as wav
d = sys.argv[1]
fs, x = wav.read(f"{d}/runup.wav")
wav.write(f"{d}/pcm.wav", fs, np.round(x / 8 * 32767).astype(np.int16))
json.dump(json.load(open(f"{d}/runup.json")), open(f"{d}/pcm.json", "w"))
PY
grep -q '^full_scale_v = ' etc/gearwatch.conf || fail "no full_scale_v line in etc/gearwatch.conf"
cp "$tmp/whole.conf" "$tmp/fs8.conf"
conf_set "$tmp/fs8.conf" source full_scale_v 8
"$gw" analyze "$tmp/pcm.wav" --config "$tmp/fs8.conf" --orders "$tmp/p.csv" > /dev/null \
	|| fail "analyze of the PCM recording exited $?"
/usr/bin/python3 - "$tmp/p.csv" <<'PY'
import csv, sys
o = [(float(a), float(b)) for a, b in list(csv.reader(open(sys.argv[1])))[1:]]
top = max(o, key=lambda r: r[1])
assert abs(top[0] - 65) < 0.01 and abs(top[1] - 1.5) < 0.03, top
PY

# overlapping blocks from the configuration: a block every half block, each of a whole one
cp "$tmp/whole.conf" "$tmp/hop.conf"
conf_set "$tmp/hop.conf" analysis block_carrier_revs 8
"$gw" analyze "$tmp/runup.wav" --config "$tmp/hop.conf" --json > "$tmp/end.json" ||
	fail "analyze, 8-revolution blocks, exited $?"
conf_set "$tmp/hop.conf" analysis block_hop_carrier_revs 4
"$gw" analyze "$tmp/runup.wav" --config "$tmp/hop.conf" --json > "$tmp/hop.json" ||
	fail "analyze, 8-revolution blocks every 4, exited $?"
/usr/bin/python3 - "$tmp/end.json" "$tmp/hop.json" <<'PY'
import json, sys
end, hop = (json.load(open(p))["block_list"] for p in sys.argv[1:])
assert len(end) >= 2 and len(hop) in (2 * len(end) - 1, 2 * len(end)), (len(end), len(hop))
for k, b in enumerate(end):
    assert hop[2 * k]["t_start_s"] == b["t_start_s"] and hop[2 * k]["t_end_s"] == b["t_end_s"], (k, b, hop[2 * k])
PY
conf_set "$tmp/hop.conf" analysis block_hop_carrier_revs 3
"$gw" analyze "$tmp/runup.wav" --config "$tmp/hop.conf" > /dev/null 2> "$tmp/err" &&
	fail "a hop of 3 in 8 revolutions was taken"
grep -q "block_hop_carrier_revs" "$tmp/err" || fail "the hop's refusal: $(cat "$tmp/err")"

# usage and input errors: status 2 for usage, 1 for input, with the offending name
set +e
"$gw" analyze > /dev/null 2> "$tmp/err"; [ $? -eq 2 ] || fail "no FILE: want status 2"
"$gw" analyze "$tmp/runup.wav" --ref planet > /dev/null 2> "$tmp/err"
[ $? -eq 2 ] || fail "--ref planet: want status 2"
grep -q "carrier or input" "$tmp/err" || fail "--ref message"
"$gw" analyze "$tmp/nothing.wav" > /dev/null 2> "$tmp/err"; [ $? -eq 1 ] || fail "missing file"
grep -q "nothing.wav" "$tmp/err" || fail "missing file message"
"$gw" analyze "$tmp/runup.wav" --config "$tmp/nothing.conf" > /dev/null 2> "$tmp/err"
[ $? -eq 1 ] || fail "missing config: want status 1"
set -e
"$gw" analyze --help | grep -q "usage: gearwatch analyze" || fail "--help"
"$gw" --help | grep -q "analyze" || fail "gearwatch --help lacks analyze"
