#!/bin/sh
# A dead tacho, through the real gearwatchd: a steady 40 s at 890 rpm replayed with its tacho
# channel stuck high (5 V) from 12 to 26 s, chattering (random spikes, 300 a second) from 12
# to 26 s, or stopping for good at 15 s. Each time the sensor fault no_tacho is in the alarm
# records within 4 s ([diagnosis] no_tacho_s = 3 after the last good pulse), the
# levels and features say speed_source vibration while the blocks go on at 890 rpm from the
# mesh lines, and when pulses return the fault clears and the tacho is the source again. A
# tacho never there, with [analysis] nominal_rpm 1.7 % off, gives the same from the start.
. tests/integration/lib/common.sh

"$GW" simulate --profile steady:890 --duration 40 --noise 0.05 --rate 25600 \
	-c etc/gearwatch.conf -o "$tmp/clean.wav" >/dev/null
$PY - "$tmp" <<'PYEOF'
import shutil, sys, warnings
import numpy as np
import scipy.io.wavfile as wavfile
tmp = sys.argv[1]
warnings.simplefilter("ignore")
rate, x = wavfile.read(tmp + "/clean.wav")
rng = np.random.default_rng(14)


def write(name, y):
    wavfile.write("%s/%s.wav" % (tmp, name), rate, y)
    shutil.copy(tmp + "/clean.json", "%s/%s.json" % (tmp, name))


a, b = 12 * rate, 26 * rate
y = x.copy()
y[a:b, -1] = 5.0                                  # stuck high: no edge at all
write("flat", y)
y = x.copy()
chat = np.zeros(b - a, dtype=np.float32)
for s in rng.integers(0, b - a - 8, 300 * 14):    # spikes of 8 samples, anywhere
    chat[s:s + 8] = 5.0
y[a:b, -1] = chat
write("chatter", y)
y = x.copy()
y[15 * rate:, -1] = 0.0                           # stops mid-run, never back
write("stop", y)
y = x.copy()
y[:, -1] = 0.0                                    # never there: [analysis] nominal_rpm
write("absent", y)
PYEOF

for name in flat chatter stop absent; do
	replay_conf "$tmp/$name.conf" "$tmp/$name.wav" "[signatures]" \
		"path = $(pwd)/etc/signatures.json" "[capture]" "enabled = false"
	conf_set "$tmp/$name.conf" state directory "$tmp/state-$name"
	# 1.7 % off the true 890 rpm
	[ $name = absent ] && conf_set "$tmp/$name.conf" analysis nominal_rpm 905
	gw_daemon_collect "$tmp/$name.jsonl" "$tmp/$name.conf"
	cp "$tmp/state-$name/events.jsonl" "$tmp/$name.events"
done

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
out = []
for name, dead_from, back_at in (("flat", 12, 26), ("chatter", 12, 26), ("stop", 15, None),
                                 ("absent", 0, None)):
    msgs = [json.loads(l) for l in open("%s/%s.jsonl" % (tmp, name))]
    lv = [m["msg"] for m in msgs if m["topic"] == "levels.testrig"]
    ft = [m["msg"] for m in msgs if m["topic"] == "features.testrig"]
    st = [m["msg"] for m in msgs if m["topic"] == "status.testrig"]
    ev = [e for e in map(json.loads, open("%s/%s.events" % (tmp, name))) if e["event"] == "alarm"]
    assert lv and ft and st and ev, (name, len(lv), len(ft), len(st), len(ev))
    end = back_at if back_at else 40
    src = {round(m["stream_time_s"]): m["speed_source"] for m in lv}
    # the tacho before, the vibration within 3 s of the death until the pulses return
    assert all(src[t] == "tacho" for t in range(5, dead_from)), (name, src)
    took = min(t for t in src if t > dead_from and src[t] == "vibration")
    # absent: seeded at 1 s, a 1.28 s frame, 1.2 s to fill the averages
    assert took <= dead_from + (2 if dead_from else 5), (name, took, src)
    assert all(src[t] == "vibration" for t in range(took, end)), (name, src)
    for m in lv:
        if took <= m["stream_time_s"] < end:
            assert abs(m["rpm"] / 890 - 1) < 5e-3, (name, m)
            assert m["operating_state"] == "steady" or m["stream_time_s"] < took + 3, (name, m)
    if back_at:
        again = min(t for t in src if t > back_at and all(src[u] == "tacho" for u in range(t, 40)))
        assert again <= back_at + 3, (name, src)
    # blocks go on, on the vibration's speed
    vib = [f for f in ft if f["speed_source"] == "vibration"]
    assert len(vib) >= 3, (name, [(f["stream_time_s"], f["speed_source"]) for f in ft])
    for f in vib:
        assert abs(f["rpm"]["mean"] / 890 - 1) < 1e-3 and f["operating_state"] == "steady", (name, f)
    # the sensor fault: raised within no_tacho_s (3) + 2 s of the death, cleared on return
    def has(e):
        return any(s["sensor"] == "tacho" and s["kind"] == "no_tacho"
                   for s in e["diagnosis"].get("sensor_faults", []))
    raised = [e for e in ev if has(e)]
    assert raised, (name, ev)
    t_raise = raised[0]["stream_time_s"]
    assert dead_from + 2 <= t_raise <= dead_from + 4 or (not dead_from and t_raise <= 4), (name, t_raise)
    assert not any(has(e) for e in ev if e["stream_time_s"] < dead_from), name
    if back_at:
        cleared = [e for e in ev if e["stream_time_s"] > t_raise and not has(e)]
        assert cleared and cleared[0]["stream_time_s"] <= back_at + 3, (name, cleared[:1])
        t_clear = cleared[0]["stream_time_s"]
    else:
        assert has(ev[-1]), (name, ev[-1])
        t_clear = None
    fin = st[-1]
    assert fin["final"] and fin["speed_source"] == ("tacho" if back_at else "vibration"), (name, fin)
    assert fin["tacho"]["state"] == ("ok" if back_at else "flat"), (name, fin["tacho"])
    out.append("%s at %d s: fault at %.1f s, vibration the source from %d s, %d blocks on it at "
               "890 rpm within 0.1 %%%s" % (name, dead_from, t_raise, took, len(vib),
               ", cleared at %.1f s, the tacho again from %d s" % (t_clear, again)
               if back_at else ", still at the end"))
print("\n".join(out))
PYEOF
