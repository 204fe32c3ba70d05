#!/bin/sh
# gearwatch modes and simulate with --model planar: modes_hz ascending with each mode's motion
# and dominant bodies, every measured frequency matched within 3 %, a recording with the
# model named in its sidecar, and clear errors for options that need the planar model.
set -eu
gw="${GW_BUILD:-build}/gearwatch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$gw" modes -c etc/gearwatch.conf --model planar --json >"$tmp/modes.json"
/usr/bin/python3 - "$tmp/modes.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
hz = d["modes_hz"]
assert d["model"] == "planar" and len(hz) == 36, d.get("model")
assert all(a <= b for a, b in zip(hz, hz[1:])), "modes_hz not ascending"
assert len(d["modes"]) == 36
for m in d["modes"]:
    assert m["motion"] in ("translation", "rotation", "mixed"), m
    assert m["dominant"], m
    for b in m["dominant"]:
        assert b["motion"] in ("translation", "rotation", "mixed") and 0.1 <= b["share"] <= 1, b
        assert b["body"].split(".")[0] in ("test", "reaction"), b
assert [m["measured_hz"] for m in d["measured_match"]] == [352, 364, 386, 406, 413]
assert all(abs(m["residual_pct"]) < 3 for m in d["measured_match"]), d["measured_match"]
PY

"$gw" simulate -c etc/gearwatch.conf --model planar --profile steady:890 --condition spall \
	--spall-severity 0.5 --spall-flank sun --duration 0.5 -o "$tmp/rec.wav"
grep -q '"model": "planar"' "$tmp/rec.json" || fail "sidecar lacks the model"

if "$gw" simulate -c etc/gearwatch.conf --model torsional --profile steady:890 --spall-flank ring \
	-o "$tmp/x.wav" 2>"$tmp/err"; then fail "--spall-flank with --model torsional succeeded"; fi
grep -q -- "--spall-flank needs the planar model" "$tmp/err" || fail "$(cat "$tmp/err")"
# without --model, the configuration's kind decides
printf '[model]\nkind = torsional\n' >"$tmp/tors.conf"
if "$gw" simulate -c "$tmp/tors.conf" --profile steady:890 --spall-flank ring -o "$tmp/x.wav" \
	2>"$tmp/err"; then fail "--spall-flank with kind = torsional succeeded"; fi
grep -q -- "--spall-flank needs the planar model" "$tmp/err" || fail "$(cat "$tmp/err")"
"$gw" simulate -c etc/gearwatch.conf --profile steady:890 --spall-flank ring --duration 0.2 \
	-o "$tmp/d.wav" || fail "--spall-flank with the default model"
grep -q '"model": "planar"' "$tmp/d.json" || fail "the default model is not planar: $(cat "$tmp/d.json")"
if "$gw" modes -c etc/gearwatch.conf --model planar --planar-params "$tmp/none.conf" \
	2>"$tmp/err"; then fail "a missing --planar-params succeeded"; fi
grep -q "none.conf" "$tmp/err" || fail "$(cat "$tmp/err")"
printf '[planar]\nk_sun_bearing_n_per_m = x\n' >"$tmp/bad.conf"
if "$gw" modes -c etc/gearwatch.conf --model planar --planar-params "$tmp/bad.conf" \
	2>"$tmp/err"; then fail "a bad parameter file succeeded"; fi
grep -q "bad.conf:2: k_sun_bearing_n_per_m: expected a number" "$tmp/err" || fail "$(cat "$tmp/err")"
echo "cli_model_planar: ok"
