# End to end diagnosis: a baseline learned from simulated healthy runs, then gearwatchd on a
# planet-spall recording must raise an alarm naming the planet (with evidence, severity and
# an event capture on disk), and on a healthy one stay ok. A realtime replay answers
# `gearwatch ctl status` and `ack`. A baseline of another gearbox is refused precisely.
. tests/integration/lib/common.sh

sim() { # sim OUT SECONDS SEED CONDITION [options]
	out=$1 secs=$2 seed=$3 cond=$4
	shift 4
	"$GW" simulate -p steady:890 -d "$secs" -r 4096 -n 0.02 -s "$seed" -C "$cond" "$@" \
		-o "$out" >/dev/null 2>&1 || fail "simulate $out"
}
# 48-revolution blocks (16.4 s at 890 rpm), as shipped: the planet comb's lines on bins;
# 0.02 g of noise against the planar model's 1.6 g (its spall's lines are some 65 dB under
# the strongest mesh line)
sim "$tmp/h1.wav" 40 101 healthy
sim "$tmp/h2.wav" 40 102 healthy
sim "$tmp/h3.wav" 40 103 healthy
sim "$tmp/healthy.wav" 40 201 healthy
sim "$tmp/spall.wav" 40 202 spall --spall-severity 0.5

cat >"$tmp/learn.conf" <<EOF2
[analysis]
block_carrier_revs = 48
EOF2
"$GW" baseline learn -c "$tmp/learn.conf" "$tmp/h1.wav" "$tmp/h2.wav" "$tmp/h3.wav" \
	-o "$tmp/baseline.json" 2>"$tmp/learn.err" || fail "baseline learn: $(cat "$tmp/learn.err")"
grep -q "blocks learned" "$tmp/learn.err" || fail "baseline learn said: $(cat "$tmp/learn.err")"

run() { # run NAME RECORDING [extra config lines]
	name=$1 rec=$2
	shift 2
	mkdir -p "$tmp/state"
	replay_conf "$tmp/$name.conf" "$rec" "[baseline]" "path = $tmp/baseline.json" \
		"[signatures]" "path = $(pwd)/etc/signatures.json" "$@"
	conf_set "$tmp/$name.conf" analysis block_carrier_revs 48
	conf_set "$tmp/$name.conf" publish wait_for_subscriber 0
	gw_daemon_run "$tmp/$name.conf" || fail "$name: gearwatchd exit $?: $(cat "$tmp/$name.err")"
	cp "$tmp/state/events.jsonl" "$tmp/$name.events"
	ls "$tmp/state" >"$tmp/$name.files"
	rm -rf "$tmp/state"
}
run spall "$tmp/spall.wav"
run healthy "$tmp/healthy.wav"

$PY - "$tmp" <<'PYEOF'
import json, os, sys
tmp = sys.argv[1]

def strict(line):  # NaN and Infinity are not JSON
    return json.loads(line, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))

def alarms(name):
    return [e for e in map(strict, open(f"{tmp}/{name}.events")) if e.get("event") == "alarm"]

sp = [a for a in alarms("spall") if a["diagnosis_state"] in ("alert", "danger")]
assert sp, "no diagnosis alarm on the spall recording"
a = sp[0]
assert a["state"] in ("alert", "danger") and a["previous"] == "ok", a
comps = {f["component"] for f in a["faults"]}
assert comps == {"planet"}, a["faults"]
f = a["faults"][0]
assert f["kind"] == "spall", f
assert 0.05 < f["severity"] < 1.0, f
assert 0 < f["confidence"] <= 1, f
assert f["evidence"] and all({"feature", "order", "db_over_baseline"} <= set(e) for e in f["evidence"]), f
assert all(e["db_over_baseline"] > 3 for e in f["evidence"]), f["evidence"]
assert a["diagnosis"]["reference"] == "baseline", a["diagnosis"]
assert abs(a["rpm"] - 890) < 5, a["rpm"]
assert isinstance(a["seq"], int) and a["wall_time"].endswith("Z") and a["stream_time_s"] > 0, a
cap = os.path.basename(a["capture"])
files = open(f"{tmp}/spall.files").read().split()
assert cap in files and cap[:-4] + ".json" in files, (cap, files)

# the evidence over time: per component its statistics and the threshold they are held to;
# the planet's crossed it, the others did not
ev = a["evidence"]
assert ev["threshold"] > 0 and ev["false_alarms_per_h"] > 0 and ev["unit_s"] > 0, ev
assert set(ev) == {"threshold", "false_alarms_per_h", "unit_s", "sun", "planet", "ring"}, ev
assert ev["planet"]["alert"] >= ev["threshold"] and ev["planet"]["level"] == a["diagnosis_state"], ev
assert ev["sun"]["level"] == "ok" and ev["ring"]["level"] == "ok", ev

# the final status (the stop record) states the design rate and the evidence
for name, state in (("spall", a["diagnosis_state"]), ("healthy", "ok")):
    stop = [e for e in map(strict, open(f"{tmp}/{name}.events")) if e.get("event") == "stop"][-1]
    sd = stop["status"]["diagnosis"]
    assert sd["state"] == state and sd["false_alarms_per_h"] == 0.0001, sd
    assert sd["evidence"]["threshold"] == ev["threshold"], sd

for a in alarms("healthy"):
    assert a["diagnosis_state"] == "ok" and a["faults"] == [], a
    assert all(a["evidence"][c]["level"] == "ok" for c in ("sun", "planet", "ring")), a
print("diagnosis alarms ok")
PYEOF
[ $? -eq 0 ] || fail "alarm content"

# The control socket on a live (realtime) replay: status, then ack once the alarm is up.
mkdir -p "$tmp/state"
replay_conf "$tmp/live.conf" "$tmp/spall.wav" "[baseline]" "path = $tmp/baseline.json" \
	"[signatures]" "path = $(pwd)/etc/signatures.json"
conf_set "$tmp/live.conf" source realtime true
conf_set "$tmp/live.conf" analysis block_carrier_revs 48
conf_set "$tmp/live.conf" publish wait_for_subscriber 0
gw_daemon_start "$tmp/live.conf"
gw_daemon_ready "$tmp/state/control.sock" 10
[ "$(stat -c %a "$tmp/state/control.sock")" = 660 ] || fail "control socket mode $(stat -c %a "$tmp/state/control.sock")"
"$GW" ctl -c "$tmp/live.conf" status >"$tmp/st1" || fail "ctl status: $(cat "$tmp/st1")"
grep -q '"ok":true' "$tmp/st1" || fail "ctl status: $(cat "$tmp/st1")"
"$GW" ctl -c "$tmp/live.conf" frobnicate >/dev/null 2>&1 && fail "ctl accepted an unknown command"
i=0
until "$GW" ctl -c "$tmp/live.conf" ack >"$tmp/ack" 2>&1; do
	i=$((i + 1))
	[ $i -gt 200 ] && fail "no alarm to acknowledge after 40 s: $(cat "$tmp/ack")"
	grep -q "nothing to acknowledge" "$tmp/ack" || fail "ctl ack: $(cat "$tmp/ack")"
	sleep 0.2
done
"$GW" ctl -c "$tmp/live.conf" status >"$tmp/st2"
grep -q '"acknowledged":true' "$tmp/st2" || fail "status after ack: $(cat "$tmp/st2")"
grep -q '"evidence":{"threshold":' "$tmp/st2" || fail "status without the evidence: $(cat "$tmp/st2")"
# live baseline learning: 2 s of stream, then the next block end writes and uses it
"$GW" ctl -c "$tmp/live.conf" learn-baseline x >/dev/null 2>&1 && fail "learn-baseline x accepted"
"$GW" ctl -c "$tmp/live.conf" learn-baseline 2 >"$tmp/learn" || fail "learn-baseline: $(cat "$tmp/learn")"
i=0
until "$GW" ctl -c "$tmp/live.conf" status | grep -q '"learned_baseline"'; do
	i=$((i + 1))
	[ $i -gt 60 ] && fail "no learned baseline after 12 s"
	sleep 0.2
done
[ -s "$tmp/state/baseline-learned.json" ] || fail "baseline-learned.json missing"
"$GW" diagnose -b "$tmp/state/baseline-learned.json" -s etc/signatures.json "$tmp/healthy.wav" \
	>/dev/null 2>"$tmp/learned.err" || fail "learned baseline unreadable: $(cat "$tmp/learned.err")"
gw_daemon_stop TERM || true
[ -e "$tmp/state/control.sock" ] && fail "control socket left behind"
rc=0
"$GW" ctl -c "$tmp/live.conf" status >/dev/null 2>&1 || rc=$?
[ $rc -eq 3 ] || fail "ctl without a daemon should exit 3, not $rc"

# A baseline made for another gearbox is refused with the gearbox named.
sed 's/"ring_teeth":65/"ring_teeth":62/' "$tmp/baseline.json" >"$tmp/other.json"
"$GW" diagnose -b "$tmp/other.json" -s etc/signatures.json "$tmp/spall.wav" 2>"$tmp/other.err" &&
	fail "a baseline of another gearbox was accepted"
grep -q "made for another gearbox (sun 16, planets 3 x 24 teeth, ring 62)" "$tmp/other.err" ||
	fail "message: $(cat "$tmp/other.err")"
echo ok
