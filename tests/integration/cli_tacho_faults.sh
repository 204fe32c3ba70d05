#!/bin/sh
# A field tacho: a steady minute at 890 rpm whose once-per-rev tacho misses 5 % of its pulses
# and has 2 % stray ones anywhere in the low part of the period (down to 0.02 of a period
# before the real pulse), analysed with the shipped configuration; and the patterns that
# make eval's independent placement gives (a stray and a missing pulse in the same period):
# a stray 5 % of a period before a missing pulse, one 1.88 periods after a pulse whose two
# successors are missing (taken, it once cost the block in progress), one 0.3 % of a period
# before a missing pulse. Every analysis block of the clean recording must come out of the
# faulty one too, its speed within 0.1 %, every missing and stray pulse counted, tracking
# never lost.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/clean.wav" --seconds 60 --rpm 890 >/dev/null
$PY - "$tmp/clean.wav" "$tmp/faulty.wav" >"$tmp/injected" <<'PYEOF'
import json, shutil, sys
import numpy as np
import scipy.io.wavfile as wavfile
src, dst = sys.argv[1], sys.argv[2]
rate, x = wavfile.read(src)
tacho = x[:, -1].copy()
rises = np.flatnonzero((tacho[1:] > 2.5) & (tacho[:-1] <= 2.5)) + 1
rng = np.random.default_rng(18)
missing, stray = [], []
prev_missing = False
def spike(at):
    width = max(2, (rises[1] - rises[0]) // 100)
    tacho[at:at + width] = 5.0
    stray.append(at / rate)
def remove(i):
    b = rises[i]
    tacho[b:b + (b - rises[i - 1]) // 5] = 0.0
    missing.append(b / rate)
# pulse index: (pulses missing, where the stray goes in periods after the pulse before them)
patterns = {200: ([200], 0.95), 400: ([400, 401], 1.88), 600: ([600], 0.997)}
for i, (gone, at) in patterns.items():
    for g in gone:
        remove(g)
    spike(rises[i - 1] + int(round(at * (rises[i] - rises[i - 1]))))
for i in range(4, len(rises) - 4):
    if any(j - 1 <= i <= max(g) + 1 for j, (g, _) in patterns.items()):
        prev_missing = False
        continue
    u = rng.random()
    a, b = rises[i - 1], rises[i]
    if u < 0.05 and not prev_missing:
        tacho[b:b + (b - a) // 5] = 0.0      # the pulse is gone
        missing.append(b / rate)
        prev_missing = True
        continue
    prev_missing = False
    if u < 0.07:
        # a spike somewhere after the previous pulse's high part, up to 0.02 period early
        start = a + int((0.12 + 0.86 * rng.random()) * (b - a))
        width = max(2, (b - a) // 100)
        if start + width < b - 1:
            tacho[start:start + width] = 5.0
            stray.append(start / rate)
x[:, -1] = tacho
wavfile.write(dst, rate, x)
shutil.copy(src[:-4] + ".json", dst[:-4] + ".json")
json.dump({"missing": sorted(missing), "stray": sorted(stray)}, sys.stdout)
PYEOF
"$GW" analyze --json "$tmp/clean.wav" >"$tmp/clean.out" || fail "analyze clean.wav"
"$GW" analyze --json "$tmp/faulty.wav" >"$tmp/faulty.out" || fail "analyze faulty.wav"
$PY - "$tmp/clean.out" "$tmp/faulty.out" "$tmp/injected" <<'PYEOF'
import json, sys
clean, faulty, inj = (json.load(open(p)) for p in sys.argv[1:4])
t = faulty["tacho"]
cb, fb = clean["block_list"], faulty["block_list"]
# the counts are those of the last block's end, read a little after it
end = fb[-1]["t_end_s"]
def between(n, times):
    return sum(x < end for x in times) <= n <= sum(x < end + 1.0 for x in times)
assert clean["tacho"]["missing"] == 0 and clean["tacho"]["extra"] == 0, clean["tacho"]
assert t["resets"] == 0, t
assert between(t["missing"], inj["missing"]) and between(t["extra"], inj["stray"]), (t, end, inj)
assert len(cb) >= 3 and len(fb) == len(cb), (len(cb), len(fb))
worst = 0
# a stray taken for the real pulse bends the angle: the speed within the block jumps
for a, b in zip(cb, fb):
    for k in ("rpm_mean", "rpm_min", "rpm_max"):
        err = abs(b[k] - a[k]) / a[k]
        worst = max(worst, err)
        assert err < 1e-3, (k, a, b)
print("field tacho: %d missing and %d stray pulses of %d counted, %d of %d blocks, speed (mean, min, max) within "
      "%.4f %%" % (t["missing"], t["extra"], t["pulses"], len(fb), len(cb), 100 * worst))
PYEOF
