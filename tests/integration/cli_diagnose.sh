# gearwatch diagnose finds the signatures gearwatchd would load: [signatures] path, else
# signatures.json beside the configuration; -s overrides both.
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
echo "diagnose finds its signatures: OK"
