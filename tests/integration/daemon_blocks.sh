#!/bin/sh
# Blocks that follow the machine (issue 14, item 2), through the real gearwatchd with the
# shipped [analysis] (48-revolution blocks, the automatic hop, sweep blocks) and [diagnosis]
# bin_rpm (100): a steady minute at 890 rpm gives at least 5 decisions (features messages);
# a 30 s run-up 300 -> 1000 rpm gives blocks end to end, each within one speed bin (or of
# the shortest length the signatures diagnose, 8 carrier revolutions, where the sweep is too
# fast for that), each saying runup, its speed range and its speed source.
. tests/integration/lib/common.sh

"$GW" simulate --profile steady:890 --duration 60 --rate 25600 -c etc/gearwatch.conf \
	-o "$tmp/steady.wav" >/dev/null
"$GW" simulate --profile ramp:300:1000:30 --rate 25600 -c etc/gearwatch.conf \
	-o "$tmp/runup.wav" >/dev/null
for name in steady runup; do
	replay_conf "$tmp/$name.conf" "$tmp/$name.wav"
	conf_set "$tmp/$name.conf" analysis block_carrier_revs 48
	conf_set "$tmp/$name.conf" state directory "$tmp/state-$name"
	gw_daemon_collect "$tmp/$name.jsonl" "$tmp/$name.conf"
done

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
feats = lambda n: [json.loads(l)["msg"] for l in open("%s/%s.jsonl" % (tmp, n))
                   if json.loads(l)["topic"] == "features.testrig"]
st = feats("steady")
assert len(st) >= 5, len(st)
for f in st:
    assert f["block"]["carrier_revs"] == 48 and f["operating_state"] == "steady", f["block"]
    assert f["speed_source"] == "tacho" and abs(f["rpm"]["mean"] / 890 - 1) < 1e-4, f["rpm"]
hop = [round(b["block"]["t_end_s"] - a["block"]["t_end_s"], 2) for a, b in zip(st, st[1:])]
assert all(abs(h - 5.46) < 0.05 for h in hop), hop      # 16 carrier revolutions at 890 rpm

ru = feats("runup")
sweep = [f for f in ru if f["operating_state"] == "runup"]
assert len(sweep) >= 5, [(f["block"], f["operating_state"]) for f in ru]
for f in sweep:
    r = f["rpm"]
    # within [diagnosis] bin_rpm, or of the shortest length (sweep_min_carrier_revs 8)
    assert r["max"] - r["min"] <= 100 or f["block"]["carrier_revs"] == 8, (r, f["block"])
    assert r["min"] <= r["mean"] <= r["max"] and f["speed_source"] == "tacho", f
    assert 8 <= f["block"]["carrier_revs"] <= 48, f["block"]
for a, b in zip(sweep, sweep[1:]):                          # end to end, none lost between
    assert 0 < b["block"]["t_start_s"] - a["block"]["t_end_s"] < 0.01, (a["block"], b["block"])
print("steady 890 rpm, 60 s: %d blocks of 48 carrier revolutions, one every %.2f s; run-up "
      "300-1000 rpm: %d blocks of %s carrier revolutions end to end, speed ranges %s rpm" %
      (len(st), hop[0], len(sweep), sorted({f["block"]["carrier_revs"] for f in sweep}),
       ", ".join("%.0f" % (f["rpm"]["max"] - f["rpm"]["min"]) for f in sweep)))
PYEOF
