# Golden replays, as gpsd's test/daemon logs and their .chk: each recording of tests/data
# (made by tests/data/make-fixtures with gearwatch simulate) replayed as fast as it goes
# through the real gearwatchd with tests/data/golden.conf must publish the features and alarm
# messages of tests/data/NAME.chk, and `gearwatch analyze --json` of it print
# tests/data/NAME.analyze.chk: field by field, strings, integers and booleans exactly,
# floating point within the relative tolerance of lib/golden.py; a missing or extra message
# or field fails with the fixture, the message index, the topic and the field.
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
echo "golden replays: OK"
