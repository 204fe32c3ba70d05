#!/bin/sh
# The tacholess fallback against the tacho, on simulated recordings of the rig with 0.2 g of
# sensor noise: a steady minute at 890 rpm and a 30 s run-up 300 -> 1000 rpm, each analysed
# by `gearwatch analyze` with the tacho and with --speed vibration (the tacho only seeds the
# vibration tracker; from its lock on the order tracking follows the mesh lines alone).
# Speed: every block's mean speed against the profile's exact mean over the block. Lines:
# steady, the averaged order spectrum's strongest lines at the same orders; run-up, the
# order map's lines (frames of 4 carrier revolutions) at the same input speed. Prints the
# figures docs/theory.md quotes.
. tests/integration/lib/common.sh

"$GW" simulate --profile steady:890 --duration 60 --noise 0.2 --rate 25600 \
	-c etc/gearwatch.conf -o "$tmp/steady.wav" >/dev/null
"$GW" simulate --profile ramp:300:1000:30 --noise 0.2 --rate 25600 \
	-c etc/gearwatch.conf -o "$tmp/runup.wav" >/dev/null
# run-up blocks of 8 carrier revolutions (the shortest sweep block): several in the sweep
cp etc/gearwatch.conf "$tmp/short.conf"
conf_set "$tmp/short.conf" analysis block_carrier_revs 8
for src in tacho vibration; do
	"$GW" analyze --json --speed $src "$tmp/steady.wav" >"$tmp/steady.$src.json" ||
		fail "analyze --speed $src steady.wav"
	"$GW" analyze --json --speed $src --config "$tmp/short.conf" --map "$tmp/runup.$src.csv" \
		"$tmp/runup.wav" >"$tmp/runup.$src.json" || fail "analyze --speed $src runup.wav"
done
$PY - "$tmp" <<'PYEOF'
import csv, json, math, sys
from collections import defaultdict
tmp = sys.argv[1]
load = lambda n: json.load(open("%s/%s.json" % (tmp, n)))


def speed_errors(d, true_mean):
    return [100 * (b["rpm_mean"] / true_mean(b) - 1) for b in d["block_list"]]


out = []
# --- steady --------------------------------------------------------------------------------
t, v = load("steady.tacho"), load("steady.vibration")
assert all(b["speed_source"] == "tacho" for b in t["block_list"]), t["block_list"]
assert all(b["speed_source"] == "vibration" for b in v["block_list"]), v["block_list"]
# the tracker locks within 2.5 s of the tacho's first speed: at most one block fewer
assert len(v["block_list"]) >= len(t["block_list"]) - 1 >= 6, (len(t["block_list"]), len(v["block_list"]))
ev = speed_errors(v, lambda b: 890.0)
assert max(map(abs, ev)) < 0.01, ev
mm = max(max(abs(b["rpm_min"] / 890 - 1), abs(b["rpm_max"] / 890 - 1)) for b in v["block_list"])
assert mm < 2e-3, v["block_list"]
# The lines within 40 dB of the strongest, as the tacho reads them, at the same size with the
# vibration's speed. The tracker follows 66 (the strongest of its candidates near Zr), which
# the planar model puts 32 dB under 129, the strongest line (2 Zr - 1, beside the 386 Hz pair):
# the tracker's phase noise on that weak line puts sidebands around 129 (about 27 dB under it,
# 0.07 carrier orders off), which crowd weaker lines out of the list of the ten strongest; they
# are held to 20 dB under it.
worst, top = 0, t["order_lines"][0]["amplitude"]
strong = [l for l in t["order_lines"] if l["amplitude"] > top / 100]
assert len(strong) >= 2, t["order_lines"]
for l in strong:
    m = [x for x in v["order_lines"] if abs(x["order"] - l["order"]) < 0.02]
    assert m, ("line %.3f missing with the vibration's speed" % l["order"], v["order_lines"])
    d = 20 * math.log10(m[0]["amplitude"] / l["amplitude"])
    worst = max(worst, abs(d))
assert worst < 0.1, worst
vtop = max(v["order_lines"], key=lambda x: x["amplitude"])
side = max([x["amplitude"] for x in v["order_lines"] if 0.02 < abs(x["order"] - vtop["order"]) < 1]
           or [0])
side_db = 20 * math.log10(side / vtop["amplitude"]) if side else -math.inf
assert side_db < -20, (side_db, v["order_lines"])
out.append("steady 890 rpm: %d blocks, mean speed within %.4f %% (min and max within %.3f %%), the %d "
           "order lines within 40 dB of the strongest within %.3f dB of the tacho's; the tracker's "
           "sidebands of the strongest %.1f dB under it" % (len(ev), max(map(abs, ev)), 100 * mm,
                                                         len(strong), worst, side_db))

# --- run-up --------------------------------------------------------------------------------
t, v = load("runup.tacho"), load("runup.vibration")
ramp = lambda b: 300 + 700 * min(0.5 * (b["t_start_s"] + b["t_end_s"]), 30) / 30
et, ev = speed_errors(t, ramp), speed_errors(v, ramp)
assert len(ev) >= 5 and all(b["speed_source"] == "vibration" for b in v["block_list"]), v["block_list"]
assert max(map(abs, ev)) < 0.1, ev


def lines(name, orders):
    """order -> [(rpm, amplitude)] of the order map's frames"""
    got = defaultdict(list)
    for r in csv.DictReader(open("%s/%s.csv" % (tmp, name))):
        o = float(r["order"])
        if o in orders:
            got[o].append((float(r["rpm"]), float(r["amplitude"])))
    return got


# the planar model's two strongest lines near the first two mesh harmonics (63 and 132 are
# 20-30 dB weaker and, in 8-revolution frames at 0.2 g of noise, differ by their noise)
orders = (66.0, 129.0)
lt, lv = lines("runup.tacho", orders), lines("runup.vibration", orders)
diffs = []
for o in orders:
    ref = sorted(lt[o])
    for rpm, a in lv[o]:
        if not 400 <= rpm <= 950:
            continue
        # the tacho's line at the same speed: linear between its two frames around it
        k = next(i for i in range(1, len(ref)) if ref[i][0] >= rpm)
        (r0, a0), (r1, a1) = ref[k - 1], ref[k]
        at = a0 + (a1 - a0) * (rpm - r0) / (r1 - r0)
        diffs.append(20 * math.log10(a / at))
diffs.sort(key=abs)
med, p90 = abs(diffs[len(diffs) // 2]), abs(diffs[int(0.9 * len(diffs))])
assert len(diffs) > 20 and med < 0.5 and p90 < 1.5, (len(diffs), med, p90)
out.append("run-up 300-1000 rpm in 30 s: %d blocks of 8 carrier revolutions, mean speed within "
           "%.4f %% (rms %.4f %%; the tacho's %.4f %%); lines 66 and 129 at the same speed "
           "(%d map frames 400-950 rpm): median %.2f dB, 90 %% within %.2f dB of the tacho's"
           % (len(ev), max(map(abs, ev)), math.sqrt(sum(x * x for x in ev) / len(ev)),
              max(map(abs, et)), len(diffs), med, p90))
print("\n".join(out))
PYEOF
