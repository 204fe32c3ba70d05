# Golden replays, as gpsd's test/daemon logs and their .chk: each recording of tests/data
# (made by tests/data/make-fixtures with gearwatch simulate) replayed as fast as it goes
# through the real gearwatchd with tests/data/golden.conf must publish the features and alarm
# messages of tests/data/NAME.chk, and `gearwatch analyze --json` of it print
# tests/data/NAME.analyze.chk: field by field, strings, integers and booleans exactly,
# floating point within the relative tolerance of lib/golden.py; a missing or extra message
# or field fails with the fixture, the message index, the topic and the field. Last, copies
# of a .chk with a value, a type, a field and a message changed must each fail, as such.
# GW_GOLDEN_UPDATE=1 (tests/data/make-fixtures --update) writes the .chk files instead.
. tests/integration/lib/common.sh

data=tests/data
fixtures="healthy planet_spall sun_crack"
failed=""
for name in $fixtures; do
	[ -s "$data/$name.wav" ] && [ -s "$data/$name.json" ] ||
		fail "$data/$name.wav or its sidecar is missing (tests/data/make-fixtures --all makes them)"
	conf="$tmp/$name.conf"
	cp "$data/golden.conf" "$conf"
	conf_set "$conf" source path "$(pwd)/$data/$name.wav"
	conf_set "$conf" publish endpoint "$gw_endpoint"
	conf_set "$conf" state directory "$tmp/state-$name"
	conf_set "$conf" signatures path "$(pwd)/etc/signatures.json"
	gw_daemon_collect "$tmp/$name.jsonl" "$conf"
	"$GW" analyze "$data/$name.wav" --config "$conf" --json >"$tmp/$name.analyze.json" \
		2>"$tmp/$name.analyze.err" || fail "$name: gearwatch analyze: $(cat "$tmp/$name.analyze.err")"
	if [ -n "${GW_GOLDEN_UPDATE:-}" ]; then
		$PY "$LIB/golden.py" record replay "$tmp/$name.jsonl" "$data/$name.chk"
		$PY "$LIB/golden.py" record analyze "$tmp/$name.analyze.json" "$data/$name.analyze.chk"
		continue
	fi
	$PY "$LIB/golden.py" compare "$name" replay "$data/$name.chk" "$tmp/$name.jsonl" ||
		failed="$failed $name"
	$PY "$LIB/golden.py" compare "$name.analyze" analyze "$data/$name.analyze.chk" \
		"$tmp/$name.analyze.json" || failed="$failed $name.analyze"
done
if [ -n "${GW_GOLDEN_UPDATE:-}" ]; then
	echo "GW_GOLDEN_UPDATE: the .chk files of $data were rewritten: review them (git diff)" \
		"and commit them with the change that explains them"
	exit 0
fi
[ -z "$failed" ] || fail "output differs from the golden files:$failed"

# The comparison can fail: copies of planet_spall.chk with one float off by 1e-6 relative, an
# integer become a float, a field renamed and the last message gone, each reported as such.
# (Not when measuring: GW_GOLDEN_RTOL then lets any float through.)
[ -z "${GW_GOLDEN_RTOL:-}" ] || exit 0
$PY - "$data/planet_spall.chk" "$tmp" <<'PYEOF'
import json, sys
chk, tmp = sys.argv[1], sys.argv[2]
msgs = [json.loads(l) for l in open(chk)]

def put(name, ms):
    with open("%s/%s.chk" % (tmp, name), "w") as f:
        f.writelines(json.dumps(m) + "\n" for m in ms)

# the last features message (the alarms between them move with the diagnosis)
k = max(i for i, m in enumerate(msgs) if m["topic"] == "features.golden")
assert k >= 2 and msgs[1]["topic"] == "features.golden", [m["topic"] for m in msgs]
open("%s/k" % tmp, "w").write(str(k))
a = json.loads(json.dumps(msgs))
a[k]["msg"]["features"]["ring_a.kurtosis"] *= 1 + 1e-6
put("float", a)
b = json.loads(json.dumps(msgs))
b[k]["msg"]["block"]["index"] = float(b[k]["msg"]["block"]["index"])
f = b[1]["msg"]["features"]
f["ring_a.kurt"] = f.pop("ring_a.kurtosis")
del b[-1]
put("shape", b)
PYEOF
for c in float shape; do
	if $PY "$LIB/golden.py" compare planet_spall replay "$tmp/$c.chk" "$tmp/planet_spall.jsonl" \
		>"$tmp/$c.out"; then
		fail "a changed .chk ($c) compared equal: $(cat "$tmp/$c.out")"
	fi
	cat "$tmp/$c.out"
done
k=$(cat "$tmp/k")
grep -q "^planet_spall: message $k (features.golden) /features/ring_a.kurtosis: expected .*, got .* (relative difference 1e-06 > " \
	"$tmp/float.out" || fail "the changed float was not reported as such"
grep -q "^planet_spall: message $k (features.golden) /block/index: expected float [0-9.]*, got integer [0-9]*$" \
	"$tmp/shape.out" || fail "the integer become a float was not reported"
grep -q "^planet_spall: message 1 (features.golden) /features/ring_a.kurt: missing" "$tmp/shape.out" &&
	grep -q "^planet_spall: message 1 (features.golden) /features/ring_a.kurtosis: unexpected field" \
		"$tmp/shape.out" || fail "the renamed field was not reported"
grep -q "^planet_spall: message [0-9]* (alarm.golden): unexpected: [0-9]* messages received, [0-9]* expected$" \
	"$tmp/shape.out" || fail "the extra message was not reported"
echo "golden replays: OK"
