# Levels every second (issue 15): simulated recordings replayed through gearwatchd as fast as
# possible (realtime = false), the levels messages checked against numpy/scipy on the same
# WAV: their number and spacing in stream time, seq, the values, the operating state of a
# steady and of a ramp profile, a threshold rule on a level raising its alarm at the first
# interval; then a paced run whose status carries the speed before the first block ends.
. tests/integration/lib/common.sh

$GW simulate --profile steady:890 --duration 7.5 --rate 25600 -c etc/gearwatch.conf \
	-o "$tmp/steady.wav" >/dev/null
$GW simulate --profile ramp:300:900:6 --rate 25600 -c etc/gearwatch.conf \
	-o "$tmp/ramp.wav" >/dev/null

# a rule on a level that any signal passes: it must rise at the first interval, not with the
# first block (2.7 s here)
replay_conf "$tmp/steady.conf" "$tmp/steady.wav" "[alarm.ring_peak]" \
	"feature = levels.ring_a.peak" "alert = 0.001" "danger = 1e9" "persist_blocks = 1"
gw_daemon_collect "$tmp/steady.jsonl" "$tmp/steady.conf"
cp "$tmp/state/events.jsonl" "$tmp/steady.events"
rm -rf "$tmp/state"

replay_conf "$tmp/ramp.conf" "$tmp/ramp.wav"
conf_set "$tmp/ramp.conf" analysis levels_interval_s 0.5
gw_daemon_collect "$tmp/ramp.jsonl" "$tmp/ramp.conf"
rm -rf "$tmp/state"

# a misspelt level is refused with its line
replay_conf "$tmp/bad.conf" "$tmp/steady.wav" "[alarm.typo]" "feature = levels.ring_a.rsm" \
	"alert = 1" "danger = 2"
if $GWD --config "$tmp/bad.conf" --check-config 2>"$tmp/bad.err"; then
	fail "a rule on levels.ring_a.rsm was accepted"
fi
grep -q "bad.conf:[0-9]*: \[alarm.typo\] feature 'levels.ring_a.rsm': expected levels.SENSOR.LEVEL" \
	"$tmp/bad.err" || fail "unexpected message: $(cat "$tmp/bad.err")"

$PY - "$tmp" <<'PYEOF'
import json, math, sys
import numpy as np
import warnings
import scipy.io.wavfile as wavfile
from scipy import signal

tmp = sys.argv[1]
warnings.simplefilter("ignore", wavfile.WavFileWarning)  # the sidecar chunk


def load(name):
    return [json.loads(l) for l in open("%s/%s.jsonl" % (tmp, name))]


def levels_of(msgs):
    lv = [m["msg"] for m in msgs if m["topic"] == "levels.testrig"]
    assert [m["seq"] for m in lv] == list(range(len(lv))), [m["seq"] for m in lv]
    return lv


def kaiser_i0(x):
    return float(np.i0(x))


# the half-band taps of dsp/levels.c: the last stage those of dsp/cot.c, single precision as
# there; the stage before it the maximally flat half-band of 11 taps, any before that of 7
HB = np.zeros(23)
for i in range(12):
    v = 0.5 if i == 0 else (0.5 * np.sinc(0.5 * i) * kaiser_i0(7 * math.sqrt(1 - i * i / 144))
                            / kaiser_i0(7) if i % 2 else 0.0)
    HB[11 + i] = HB[11 - i] = np.float32(v)
HB11 = np.array([3, 0, -25, 0, 150, 256, 150, 0, -25, 0, 3]) / 512
HB7 = np.array([-1, 0, 9, 16, 9, 0, -1]) / 32


def reference(wav, sens_mv_per_g, n):
    """What the levels must say: the definitions of dsp/levels.h, written again in numpy."""
    rate, x = wavfile.read(wav)
    out = []
    for ch, sens in enumerate(sens_mv_per_g):
        a = x[:, ch].astype(np.float64) * 9.80665 * 1000 / sens
        # the velocity band at rate / 2^stages >= 5 kHz: causal half-band decimators (output
        # j = sum_k h[k] in[2j + 1 - k]), decimated sample j complete at frame D (j + 1) - 1
        b, band_rate, stages = a, float(rate), 0
        while band_rate / 2 >= 5000:
            band_rate /= 2
            stages += 1
        for k in range(stages):
            taps = HB if k == stages - 1 else HB11 if k == stages - 2 else HB7
            b = signal.lfilter(taps, [1.0], b)[1::2]
        d = round(rate / band_rate)
        hp = signal.butter(8, 10, "highpass", fs=band_rate, output="sos")
        lp = signal.butter(8, 1000, "lowpass", fs=band_rate, output="sos")
        y = signal.sosfilt(lp, signal.sosfilt(hp, b))
        # the trapezoid's gain corrected by the 3-tap FIR -1/12, 7/6, -1/12
        c = signal.lfilter([-1 / 12, 7 / 6, -1 / 12], [1.0], y)
        v = np.cumsum((c + np.concatenate(([0.0], c[:-1]))) * 0.5 / band_rate)
        done = d * (np.arange(len(v)) + 1) - 1
        per = []
        for k in range(len(a) // n):
            s, w = a[k * n:(k + 1) * n], v[(done >= k * n) & (done < (k + 1) * n)]
            rms, peak = math.sqrt(np.mean(s * s)), np.max(np.abs(s))
            c = s - s.mean()
            per.append({"rms": rms, "peak": peak, "crest": peak / rms,
                        "kurtosis": np.mean(c ** 4) / np.mean(c ** 2) ** 2,
                        "velocity_rms": 1000 * math.sqrt(np.mean(w * w))})
        out.append(per)
    return rate, len(x), out


# --- steady, 1 s intervals -----------------------------------------------------------------
msgs = load("steady")
lv = levels_of(msgs)
rate, frames, ref = reference(tmp + "/steady.wav", (101.3, 98.68), 25600)
assert len(lv) == frames // 25600 == 7, (len(lv), frames)
for k, m in enumerate(lv):
    assert m["stream_time_s"] == k + 1.0 and m["interval_s"] == 1.0, m
    assert m["frames"] == 25600, m
    assert abs(m["rpm"] - 890) < 890 * 0.002, m["rpm"]
    assert m["operating_state"] == ("unknown" if k < 2 else "steady"), (k, m["operating_state"])
    assert set(m["levels"]) == {"%s.%s" % (s, q) for s in ("ring_a", "ring_b") for q in
                                ("rms", "peak", "crest", "kurtosis", "velocity_rms")}, m
    for ch, s in enumerate(("ring_a", "ring_b")):
        for q, want in ref[ch][k].items():
            got = m["levels"]["%s.%s" % (s, q)]
            assert abs(got - want) <= 1e-6 * abs(want) + 1e-9, (k, s, q, got, want)
# the mesh (190 Hz and harmonics) is inside the velocity band: a velocity well above zero
assert lv[-1]["levels"]["ring_a.velocity_rms"] > 1, lv[-1]["levels"]

# the level rule: its alarm at the first interval, logged, with the rule in it
alarms = [m["msg"] for m in msgs if m["topic"] == "alarm.testrig" and m["msg"]["change"]]
assert alarms and alarms[0]["state"] == "alert", alarms
assert alarms[0]["stream_time_s"] == 1.0, alarms[0]
rule = [r for r in alarms[0]["rules"] if r["alarm"] == "ring_peak"][0]
assert rule["feature"] == "levels.ring_a.peak" and rule["level"] == "alert", rule
assert abs(rule["value"] - lv[0]["levels"]["ring_a.peak"]) < 1e-9, rule
events = [json.loads(l) for l in open(tmp + "/steady.events")]
logged = [e for e in events if e.get("event") == "alarm"]
assert logged and logged[0]["seq"] == alarms[0]["seq"] and logged[0]["stream_time_s"] == 1.0, logged
assert lv[0]["alarm_state"] == "alert", lv[0]

final = msgs[-1]["msg"]
assert final["final"] and final["publish"]["levels"] == 7, final["publish"]
assert final["processing"]["levels"] == 7, final["processing"]
assert final["publish"]["queue"]["dropped"]["levels"] == 0, final["publish"]
assert abs(final["rpm"] - 890) < 2 and final["operating_state"] == "steady", final

# --- ramp 300 -> 900 rpm in 6 s, 0.5 s intervals --------------------------------------------
lv = levels_of(load("ramp"))
rate, frames, _ = reference(tmp + "/ramp.wav", (101.3, 98.68), 12800)
assert len(lv) == frames // 12800 == 12, (len(lv), frames)
for k, m in enumerate(lv):
    assert m["stream_time_s"] == (k + 1) * 0.5 and m["interval_s"] == 0.5, m
    # 100 rpm/s: the mean between two pulses an interval apart, the later one within two
    # periods (0.4 s at 300 rpm, one pulse a revolution) before the end: between the speed
    # an interval and two periods before the end and the speed half an interval before it.
    # The tacho locks on four pulses and confirms with a fifth: nothing in the first second.
    end = m["stream_time_s"]
    if end <= 1.0:
        continue
    assert 300 + 100 * (end - 0.5 - 0.4) < m["rpm"] < 300 + 100 * (end - 0.25), (k, m["rpm"])
states = [m["operating_state"] for m in lv]
# unknown until the dwell (3 s, 6 intervals) holds rpm values, the first one after 1 s
first = states.index("runup") if "runup" in states else len(states)
assert 5 <= first <= 7 and set(states[:first]) == {"unknown"} and set(states[first:]) == {"runup"}, states
PYEOF

# paced: the status carries the speed and the state before the first block (2.7 s) ends
replay_conf "$tmp/paced.conf" "$tmp/steady.wav"
conf_set "$tmp/paced.conf" source realtime true
conf_set "$tmp/paced.conf" source max_frames 64000
conf_set "$tmp/paced.conf" publish status_interval_s 0.2
gw_daemon_collect "$tmp/paced.jsonl" "$tmp/paced.conf"
$PY - "$tmp" <<'PYEOF'
import json, sys
msgs = [json.loads(l)["msg"] for l in open(sys.argv[1] + "/paced.jsonl")]
st = [m for m in msgs if m["topic"] == "status.testrig" and m["state"] == "running"]
early = [m for m in st if m["stream_time_s"] < 2.0 and m["rpm"] is not None]
assert early, [(m["stream_time_s"], m["rpm"]) for m in st]
assert abs(early[0]["rpm"] - 890) < 2, early[0]
assert early[0]["operating_state"] == "unknown", early[0]
assert not any(m["topic"] == "features.testrig" and m["stream_time_s"] < 2.0 for m in msgs)
PYEOF
echo "daemon_levels: OK"
