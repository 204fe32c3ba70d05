#!/bin/sh
# One severity, one confidence (docs/theory.md §6, common/diag/diagnosis.h): the same
# recording through `gearwatchd` (replay) and `gearwatch diagnose` gives, for the block at
# each alarm change, the same faults with the same severity, interval, confidence and rise,
# both from one function (gw_diag_fault_json). With the model's signatures a seed-size
# spall has a severity near 1; with a learned baseline and no signature the severity is
# null, rise_db says how far the lines stand over the baseline, and confidence is still a
# number in (0, 1]. No message and no line of output holds a NaN.
. tests/integration/lib/common.sh

"$GW" simulate -p steady:890 -C spall -r 4096 -d 40 -n 0.02 -s 31 -o "$tmp/spall.wav" \
	>/dev/null 2>&1 || fail "simulate spall"
"$GW" simulate -p steady:890 -r 4096 -d 40 -n 0.02 -s 32 -o "$tmp/h1.wav" >/dev/null 2>&1 &&
	"$GW" simulate -p steady:890 -r 4096 -d 40 -n 0.02 -s 33 -o "$tmp/h2.wav" \
	>/dev/null 2>&1 || fail "simulate healthy"

# run NAME [extra config lines]: the daemon's event log and diagnose's blocks
run() {
	name=$1
	shift
	mkdir -p "$tmp/$name" "$tmp/state"
	replay_conf "$tmp/$name/gearwatch.conf" "$tmp/spall.wav" "$@"
	conf_set "$tmp/$name/gearwatch.conf" analysis block_carrier_revs 48
	conf_set "$tmp/$name/gearwatch.conf" publish wait_for_subscriber 0
	gw_daemon_run "$tmp/$name/gearwatch.conf" ||
		fail "$name: gearwatchd exit $?: $(cat "$tmp/$name/gearwatch.err")"
	cp "$tmp/state/events.jsonl" "$tmp/$name/events.jsonl"
	rm -rf "$tmp/state"
	"$GW" diagnose -c "$tmp/$name/gearwatch.conf" --json "$tmp/spall.wav" \
		>"$tmp/$name/diagnose.json" 2>"$tmp/$name/diagnose.err" ||
		fail "$name: diagnose: $(cat "$tmp/$name/diagnose.err")"
	"$GW" diagnose -c "$tmp/$name/gearwatch.conf" "$tmp/spall.wav" >"$tmp/$name/diagnose.txt" ||
		fail "$name: diagnose (text)"
	! grep -qi nan "$tmp/$name/events.jsonl" "$tmp/$name/diagnose.json" "$tmp/$name/diagnose.txt" ||
		fail "$name: a NaN in the output"
}
run model "[signatures]" "path = $(pwd)/etc/signatures.json"
cat >"$tmp/learn.conf" <<EOF2
[analysis]
block_carrier_revs = 48
EOF2
"$GW" baseline learn -c "$tmp/learn.conf" "$tmp/h1.wav" "$tmp/h2.wav" -o "$tmp/baseline.json" \
	2>"$tmp/learn.err" || fail "baseline learn: $(cat "$tmp/learn.err")"
run baseline "[baseline]" "path = $tmp/baseline.json"

$PY - "$tmp" <<'PYEOF' || fail "the views disagree"
import json, sys
tmp = sys.argv[1]
KEYS = ("component", "kind", "severity", "severity_low", "severity_high", "rise_db",
        "confidence", "z")

def same(a, b):
    if a is None or b is None or isinstance(a, str):
        return a == b
    return abs(a - b) <= 1e-4 * max(1, abs(a))

for name in ("model", "baseline"):
    events = [json.loads(l) for l in open(f"{tmp}/{name}/events.jsonl")]
    alarms = [e for e in events if e.get("event") == "alarm" and e["faults"]]
    blocks = [json.loads(l) for l in open(f"{tmp}/{name}/diagnose.json")]
    assert alarms, (name, "no alarm with faults")
    for a in alarms:
        b = [b for b in blocks if abs(b["t_end_s"] - a["stream_time_s"]) < 0.01]
        assert len(b) == 1, (name, a["stream_time_s"], [x["t_end_s"] for x in blocks])
        b = b[0]
        assert len(a["faults"]) == len(b["faults"]), (name, a["faults"], b["faults"])
        for fa, fb in zip(a["faults"], b["faults"]):
            for k in KEYS:
                assert same(fa.get(k), fb.get(k)), (name, k, fa.get(k), fb.get(k))
            assert fa["evidence"] == fb["evidence"] or all(
                same(x["db_over_baseline"], y["db_over_baseline"])
                for x, y in zip(fa["evidence"], fb["evidence"])), (name, fa, fb)
        planet = [f for f in a["faults"] if f["component"] == "planet"]
        assert planet, (name, a["faults"])
        p = planet[0]
        assert 0 < p["confidence"] <= 1, p
        if name == "model":
            assert p["kind"] == "spall" and 0.7 < p["severity"] < 1.3, p
            assert p["severity_low"] <= p["severity"] <= p["severity_high"], p
        else:
            assert p["kind"] == "local" and p["severity"] is None, p
            assert p["severity_low"] is None and p["rise_db"] > 6, p
        print(f"{name}: t {a['stream_time_s']:.1f} s, daemon and diagnose: "
              + "; ".join(f"{f['component']} {f['kind']} severity {f['severity']} "
                          f"[{f['severity_low']}, {f['severity_high']}] rise {f['rise_db']} dB "
                          f"confidence {f['confidence']:.3f}" for f in a["faults"]))
PYEOF
grep -qE 'planet spall sev [0-9.]+ \[[0-9.]+-[0-9.]*\] conf [0-9.]+' "$tmp/model/diagnose.txt" ||
	fail "text (model): $(tail -n 3 "$tmp/model/diagnose.txt")"
grep -qE 'planet local sev unknown \(\+[0-9.]+ dB\) conf [0-9.]+' "$tmp/baseline/diagnose.txt" ||
	fail "text (baseline): $(tail -n 3 "$tmp/baseline/diagnose.txt")"
# the example clients print a fault of the daemon's alarm as diagnose prints that block's
$PY - "$tmp" tools/examples/python <<'PYEOF' || fail "the Python example prints another fault text"
import json, sys
tmp, ex = sys.argv[1], sys.argv[2]
sys.path.insert(0, ex)
import alarms
for name in ("model", "baseline"):
    text = open(f"{tmp}/{name}/diagnose.txt").read().splitlines()
    for a in (json.loads(l) for l in open(f"{tmp}/{name}/events.jsonl")):
        if a.get("event") != "alarm" or not a["faults"]:
            continue
        line = [l for l in text if l.split()[1:3] == [f"{a['stream_time_s']:.1f}", "s"]]
        assert len(line) == 1, (name, a["stream_time_s"])
        for f in a["faults"]:
            assert " " + alarms.describe_fault(f) in line[0], (alarms.describe_fault(f), line[0])
        print(f"{name}: alarms.py prints {alarms.describe(a)}")
PYEOF
if command -v node >/dev/null && [ -d "$build/node-examples/node_modules/zeromq" ]; then
	for name in model baseline; do
		grep '"event":"alarm"' "$tmp/$name/events.jsonl" | grep -v '"faults":\[\]' | head -n 1 >"$tmp/one.json"
		NODE_PATH="$build/node-examples/node_modules" node -e '
			const src = require("fs").readFileSync(process.argv[1], "utf8");
			const m = {}; new Function("module", "require", "process",
				src.replace(/^#!.*\n/, "").replace(/main\(\)\.catch[\s\S]*$/, "") +
				"module.describe = describe;")(m, require, process);
			console.log(m.describe(JSON.parse(require("fs").readFileSync(process.argv[2], "utf8"))));
		' tools/examples/node/alarms.js "$tmp/one.json" >"$tmp/node.out" || fail "node example"
		$PY - "$tmp/node.out" "$tmp/$name/diagnose.txt" <<'PYEOF' ||
import re, sys
printed = open(sys.argv[1]).read().strip()
# each fault as "COMPONENT KIND sev ... conf X", wherever it stands in the line (the first
# one follows the state, the others a "; ")
faults = re.findall(r"(?:sun|planet|ring) \S+ sev .*? conf [0-9.]+", printed)
text = open(sys.argv[2]).read()
assert faults and all(" " + f in text for f in faults), (faults, text)
PYEOF
			fail "$name: alarms.js printed $(cat "$tmp/node.out"), diagnose: $(cat "$tmp/$name/diagnose.txt")"
		echo "$name: alarms.js prints $(cat "$tmp/node.out")"
	done
else
	echo "SKIP the node example's text: node or its zeromq package not here (people_examples installs it)"
fi
echo "daemon and diagnose agree on severity and confidence: OK"
