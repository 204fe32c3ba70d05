# gearwatch diagnose finds the signatures gearwatchd would load: [signatures] path, else
# signatures.json beside the configuration; -s overrides both. A [baseline] path that is a
# plain feature file is no learned baseline, for diagnose as for the daemon (conf/diagref.h).
# --json carries the evidence over time per component and never a NaN; a configuration
# with the old persist_k is refused with the key that replaced it.
. tests/integration/lib/common.sh

mkdir -p "$tmp/conf" "$tmp/other"
cp etc/gearwatch.conf "$tmp/conf/gearwatch.conf"
"$GW" simulate -p steady:890 -C spall -r 8192 -d 34 -c "$tmp/conf/gearwatch.conf" \
	-o "$tmp/spall.wav" >/dev/null
# no signatures anywhere: nothing to compare with
set +e
"$GW" diagnose -c "$tmp/conf/gearwatch.conf" "$tmp/spall.wav" >"$tmp/out" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "no signatures: exit $rc"
grep -qF "the diagnosis needs a healthy baseline" "$tmp/err" || fail "no signatures: $(cat "$tmp/err")"
# beside the configuration: found, and the spall named with a severity
cp etc/signatures.json "$tmp/conf/signatures.json"
"$GW" diagnose -c "$tmp/conf/gearwatch.conf" "$tmp/spall.wav" >"$tmp/out"
grep -qE '^ *1 .* danger +planet spall sev [0-9.]+ \[[0-9.]+-[0-9.]*\] conf [0-9.]+$' "$tmp/out" ||
	fail "beside the configuration: $(cat "$tmp/out")"
tail -n 1 "$tmp/out" | grep -qF "worst state danger, planet (reference model)" ||
	fail "summary: $(tail -n 1 "$tmp/out")"
# [signatures] path wins over the file beside the configuration
printf '{}\n' >"$tmp/conf/signatures.json"
awk -v p="$(pwd)/etc/signatures.json" '/^\[/ { sec = $0 } sec == "[signatures]" && /^path =/ \
	{ $0 = "path = " p } { print }' "$tmp/conf/gearwatch.conf" >"$tmp/conf/g2.conf"
mv "$tmp/conf/g2.conf" "$tmp/conf/gearwatch.conf"
"$GW" diagnose -c "$tmp/conf/gearwatch.conf" "$tmp/spall.wav" | tail -n 1 |
	grep -qF "worst state danger, planet" || fail "[signatures] path was not used"
# -s wins over [signatures] path: a file that is not signatures is refused by name
set +e
"$GW" diagnose -c "$tmp/conf/gearwatch.conf" -s "$tmp/conf/signatures.json" "$tmp/spall.wav" \
	>/dev/null 2>"$tmp/err"
rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qF "$tmp/conf/signatures.json" "$tmp/err" ||
	fail "-s not used: exit $rc, $(cat "$tmp/err")"
# a plain feature file as [baseline] path: the model instead, said so, as gearwatchd does
printf '{"ring_a.rms": 1.5}\n' >"$tmp/conf/features.json"
conf_set "$tmp/conf/gearwatch.conf" baseline path "$tmp/conf/features.json"
"$GW" diagnose -c "$tmp/conf/gearwatch.conf" --json "$tmp/spall.wav" >"$tmp/json" 2>"$tmp/err" ||
	fail "plain feature file as baseline: $(cat "$tmp/err")"
grep -qF "features.json" "$tmp/err" && grep -qF "the diagnosis compares with the model instead" \
	"$tmp/err" || fail "plain feature file: no note: $(cat "$tmp/err")"
$PY - "$tmp/json" <<'PYEOF' || fail "diagnose --json"
import json, sys
def nan(c):
    raise ValueError("not JSON: " + c)
rows = [json.loads(l, parse_constant=nan) for l in open(sys.argv[1])]
# 48-revolution blocks every 16 (the automatic hop)
assert len(rows) == 4, len(rows)
ev = [r["evidence"] for r in rows]
for e in ev:
    assert e["threshold"] > 0 and e["false_alarms_per_h"] == 0.0001 and e["unit_s"] == 16, e
# one 48-revolution block of the spall is evidence enough (2 of 3 blocks needed two): its
# planet statistic crosses the threshold at once, the others stay at 0
for r, e in zip(rows, ev):
    assert r["state"] == "danger" and e["planet"]["level"] == "danger", r
    assert e["planet"]["alert"] >= e["threshold"] and e["planet"]["danger"] >= e["threshold"], e
    assert e["sun"]["level"] == "ok" and e["ring"]["level"] == "ok", e
PYEOF
# the old k-of-n keys name their replacement, file and line
printf '[diagnosis]\nalert_z = 6\npersist_k = 2\n' >"$tmp/old.conf"
set +e
"$GW" diagnose -c "$tmp/old.conf" "$tmp/spall.wav" >/dev/null 2>"$tmp/err"
rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qF "$tmp/old.conf:3: 'persist_k' in [diagnosis] is no longer a key" \
	"$tmp/err" && grep -qF "false_alarms_per_h" "$tmp/err" || fail "persist_k: exit $rc, $(cat "$tmp/err")"
echo "diagnose finds its signatures and baseline as gearwatchd, evidence in --json: OK"
