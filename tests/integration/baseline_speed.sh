# The speed-aware baseline end to end: learned from a steady 890 rpm run and a 300 -> 1000 rpm
# run-up, a planet spall at 600 rpm steady (a speed only the run-up covered) is found against
# the run-up's bins, and another healthy run-up diagnosed against bins learned from three
# run-ups alone (one gives 3 to 5 blocks a bin: too few for a robust spread) raises no alarm (a bin mixing steady 890 rpm blocks with the
# sweep's is not a fair reference for a sweep: docs/theory.md §6); a steady
# run at 450 rpm, where the run-up gave too few
# blocks, is "not learned at this speed" in gearwatch diagnose, in gearwatchd's features and
# alarm messages, and never an alarm. Then `gearwatch ctl learn-baseline` on a live replay
# lists its bins while learning and in status after.
. tests/integration/lib/common.sh

# 0.02 g of noise: the planar model's healthy level at 600 rpm is a few tenths of a g, and a
# spall in 8-revolution blocks against bins of 4 to 7 blocks needs it (at 0.1 g the seed's
# spall stayed below alert there)
sim() { # sim OUT PROFILE SEED [options]
	out=$1 prof=$2 seed=$3
	shift 3
	"$GW" simulate -p "$prof" -r 4096 -n 0.02 -s "$seed" "$@" -o "$out" >/dev/null 2>&1 ||
		fail "simulate $out"
}
# the run-up passes 300 -> 500 rpm in 2 s (inside the skipped first block), then 500 -> 1000
# in 100 s (4 to 7 blocks of 8 carrier revolutions per bin: 8 is the shortest block whose
# lines the signatures resolve)
printf '0,300\n2,500\n102,1000\n' >"$tmp/runup.csv"
sim "$tmp/st890.wav" steady:890 11 -d 20
sim "$tmp/runup.wav" "csv:$tmp/runup.csv" 12
sim "$tmp/runup2.wav" "csv:$tmp/runup.csv" 13
sim "$tmp/runup3.wav" "csv:$tmp/runup.csv" 16
sim "$tmp/runup4.wav" "csv:$tmp/runup.csv" 17
sim "$tmp/st450.wav" steady:450 14 -d 30
sim "$tmp/sp600.wav" steady:600 15 -d 30 -C spall --spall-severity 1
sigs=$(pwd)/etc/signatures.json
cat >"$tmp/b.conf" <<EOF2
[analysis]
block_carrier_revs = 8
[signatures]
path = $sigs
EOF2

"$GW" baseline learn -c "$tmp/b.conf" "$tmp/st890.wav" "$tmp/runup.wav" -o "$tmp/base.json" \
	2>"$tmp/learn.err" || fail "baseline learn: $(cat "$tmp/learn.err")"
"$GW" baseline show -c "$tmp/b.conf" "$tmp/base.json" >"$tmp/show" || fail "baseline show"
for f in "$tmp/learn.err" "$tmp/show"; do
	# the run-up's blocks vary in speed, the steady run's do not: bins of their own
	grep -Eq '^  500-600 +8 varying +[0-9]+  learned$' "$f" || fail "500-600 not learned: $(cat "$f")"
	grep -Eq '^  600-700 +8 varying +[0-9]+  learned$' "$f" || fail "600-700 not learned: $(cat "$f")"
	grep -Eq '^  800-900 +8 steady +[0-9]+  learned$' "$f" || fail "800-900 steady: $(cat "$f")"
	grep -Eq '^  400-500 +[0-9]+ [a-z]+ +[0-9]+  learned$' "$f" && fail "400-500 learned: $(cat "$f")"
	grep -q '^learned speeds: 800-900 rpm at 8 revs; 500-1000 rpm at 8 revs varying$' "$f" ||
		fail "learned speeds: $(cat "$f")"
done
grep -q "runup.wav: [0-9]* blocks, [0-9]* learned, 0 skipped" "$tmp/learn.err" ||
	fail "per file: $(cat "$tmp/learn.err")"
head -n 1 "$tmp/show" | grep -q "version 5, [0-9]* blocks learned, 0 skipped" ||
	fail "show: $(head -n 1 "$tmp/show")"

"$GW" baseline learn -c "$tmp/b.conf" "$tmp/runup.wav" "$tmp/runup3.wav" "$tmp/runup4.wav" \
	-o "$tmp/sweep.json" 2>/dev/null || fail "baseline learn from run-ups alone"
"$GW" diagnose -c "$tmp/b.conf" -b "$tmp/sweep.json" --json "$tmp/runup2.wav" >"$tmp/drun" ||
	fail "diagnose run-up"
"$GW" diagnose -c "$tmp/b.conf" -b "$tmp/base.json" --json "$tmp/st450.wav" >"$tmp/d450" ||
	fail "diagnose 450"
"$GW" diagnose -c "$tmp/b.conf" -b "$tmp/base.json" --json "$tmp/sp600.wav" >"$tmp/s600" ||
	fail "diagnose spall 600"
"$GW" diagnose -c "$tmp/b.conf" -b "$tmp/base.json" "$tmp/st450.wav" | tail -n 1 >"$tmp/s450"
grep -Eq 'worst state ok \(reference baseline; [0-9]+ blocks not learned at their speed\)$' \
	"$tmp/s450" || fail "450 summary: $(cat "$tmp/s450")"
$PY - "$tmp" <<'PYEOF' || fail "diagnose results"
import json, re, sys
tmp = sys.argv[1]
drun = [json.loads(l) for l in open(f"{tmp}/drun")]
d450 = [json.loads(l) for l in open(f"{tmp}/d450")]
assert len(drun) >= 20 and len(d450) >= 4, (len(drun), len(d450))
assert sum(b["status"] == "diagnosed" for b in drun) >= 20, drun
# no alarm; a single block may list a fault (the model's lines change steeply with speed),
# the evidence over time absorbs it. The first block holds the model's start-up (the jump to
# 500 rpm at 100 rpm/s), which the learner skipped in the first run-up as well
drun = drun[1:]
for b in drun:
    assert b["status"] in ("diagnosed", "not_learned"), b
    assert b["state"] == "ok", b
flagged = [b for b in drun if b["faults"]]
assert len(flagged) <= len(drun) // 10, flagged
for b in d450:
    assert b["status"] == "not_learned" and b["state"] == "ok" and b["faults"] == [], b
    assert b["score"] is None and b["lines"] == 0, b
    assert re.fullmatch(r"not learned at this speed: 450 rpm, 8-revolution blocks: bin "
                        r"400-500 rpm has [0-2] of the 3 blocks needed \(learned: 800-900 rpm "
                        r"at 8 revs; 500-1000 rpm at 8 revs varying\)", b["reason"]), b["reason"]
# the bins the run-up gave are a real reference: a spall at 600 rpm is found against them
s600 = [json.loads(l) for l in open(f"{tmp}/s600")]
assert any(b["state"] in ("alert", "danger") for b in s600), s600
assert all(b["status"] == "diagnosed" for b in s600), s600
assert any("planet" in {f["component"] for f in b["faults"]} for b in s600), s600
print("diagnose: the second run-up diagnosed, ok; a spall at 600 rpm found; 450 rpm not learned, ok")
PYEOF

# gearwatchd on the 450 rpm run: every features message says not_learned, no alarm
mkdir -p "$tmp/state"
replay_conf "$tmp/d450.conf" "$tmp/st450.wav" "[baseline]" "path = $tmp/base.json" \
	"[signatures]" "path = $sigs"
conf_set "$tmp/d450.conf" analysis block_carrier_revs 4
gw_daemon_collect "$tmp/m450" "$tmp/d450.conf"
$PY - "$tmp/m450" <<'PYEOF' || fail "daemon messages at 450 rpm"
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
alarms = [m["msg"] for m in msgs if m["topic"].startswith("alarm.")]
assert len(feats) >= 4, len(feats)
for f in feats:
    assert f["diagnosis"]["status"] == "not_learned", f["diagnosis"]
    assert "not learned at this speed" in f["diagnosis"]["reason"], f["diagnosis"]
for a in alarms:
    assert a["diagnosis_state"] == "ok" and a["faults"] == [], a
last = [a for a in alarms if a["diagnosis"]["status"] != "waiting"][-1]
assert last["diagnosis"]["status"] == "not_learned", last["diagnosis"]
print("gearwatchd: %d features messages not_learned, no alarm" % len(feats))
PYEOF
rm -rf "$tmp/state"

# live learning on a realtime replay of the 890 rpm run: status lists the bins as they fill
mkdir -p "$tmp/state"
replay_conf "$tmp/live.conf" "$tmp/st890.wav" "[signatures]" "path = $sigs"
conf_set "$tmp/live.conf" analysis block_carrier_revs 4
conf_set "$tmp/live.conf" source realtime true
conf_set "$tmp/live.conf" publish wait_for_subscriber 0
gw_daemon_start "$tmp/live.conf"
gw_daemon_ready "$tmp/state/control.sock" 10
"$GW" ctl -c "$tmp/live.conf" learn-baseline 6 >"$tmp/learn" || fail "learn-baseline: $(cat "$tmp/learn")"
grep -q '"bin_rpm":100' "$tmp/learn" && grep -q '"min_blocks":3' "$tmp/learn" ||
	fail "learn-baseline reply: $(cat "$tmp/learn")"
i=0
until "$GW" ctl -c "$tmp/live.conf" status >"$tmp/st" && grep -q '"rpm_lo":800' "$tmp/st"; do
	i=$((i + 1))
	[ $i -gt 50 ] && fail "no bin while learning after 10 s: $(cat "$tmp/st")"
	sleep 0.2
done
grep -q '"learning":{' "$tmp/st" || fail "status while learning: $(cat "$tmp/st")"
i=0
until "$GW" ctl -c "$tmp/live.conf" status >"$tmp/st" && grep -q '"learned_baseline"' "$tmp/st"; do
	i=$((i + 1))
	[ $i -gt 60 ] && fail "no learned baseline after 12 s: $(cat "$tmp/st")"
	sleep 0.2
done
gw_daemon_stop TERM || true
$PY - "$tmp/st" <<'PYEOF' || fail "status after learning"
import json, sys
st = json.load(open(sys.argv[1]))
bins = st["baseline_bins"]
assert [b["rpm_lo"] for b in bins] == [800], bins
assert bins[0]["learned"] and bins[0]["blocks"] >= 3 and bins[0]["carrier_revs"] == 4, bins
assert bins[0]["speed_varies"] is False, bins
assert st["blocks_not_learned"] == 0, st
print("live: learned", bins)
PYEOF
"$GW" baseline show -c "$tmp/b.conf" "$tmp/state/baseline-learned.json" | grep -Eq '^  800-900 +4 steady +[0-9]+  learned$' ||
	fail "baseline show of the live baseline"
echo "speed-aware baseline: OK"
