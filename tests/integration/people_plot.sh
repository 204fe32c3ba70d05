#!/bin/sh
# gearwatch plot (every kind) and gearwatch compare end to end: simulator recordings, a real
# gearwatchd replay for the trend (its event log and a subscriber's capture), PNGs of the
# requested size (IHDR width and height), and the numbers behind them.
. tests/integration/lib/common.sh

# png_size FILE: "W H" from the IHDR chunk, after checking the PNG signature
png_size() {
	[ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "$1 is not a PNG"
	od -An -tu1 -j16 -N8 "$1" | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }'
}
expect_png() { # expect_png FILE W H
	[ -s "$1" ] || fail "$1 missing"
	[ "$(png_size "$1")" = "$2 $3" ] || fail "$1 is $(png_size "$1"), expected $2 $3"
}
data() { grep -v '^#' "$1"; }

sim() { "$GW" simulate --rate 25600 "$@" 2>"$tmp/sim.err" || fail "simulate $*: $(cat "$tmp/sim.err")"; }
sim --profile steady:890 --condition spall --duration 6 -o "$tmp/spall.wav"
sim --profile steady:890 --condition spall --duration 0.3 --tvms "$tmp/tvms.csv"
sim --profile steady:890 --duration 6 -o "$tmp/healthy.wav"
sim --profile ramp:200:1000:6 -o "$tmp/runup.wav"
cat >"$tmp/a.conf" <<'CONF'
[analysis]
block_carrier_revs = 8
CONF

# --- spectrum: the mesh harmonics and the families' nominal lines (docs/theory.md section 3)
"$GW" plot spectrum "$tmp/spall.wav" -c "$tmp/a.conf" -o "$tmp/spec.png" -s 800x480 -d "$tmp/spec"
expect_png "$tmp/spec.png" 800 480
data "$tmp/spec/mesh.dat" | grep -q "^1 65\.000000 65\.0000 " || fail "mesh order 65"
data "$tmp/spec/mesh.dat" | grep -q "^2 130\.000000 " || fail "mesh order 130"
data "$tmp/spec/spectrum.dat" | grep -q "^65\.000000 " || fail "no spectrum bin at order 65"
for o in 60.9375 73.1250 121.8750 134.0625; do
	data "$tmp/spec/family_sun.dat" | awk -v o=$o '$2 == o { f = 1 } END { exit !f }' ||
		fail "sun family lacks carrier order $o"
done
data "$tmp/spec/family_planet.dat" | awk '$2 == 67.7083 { f = 1 } END { exit !f }' ||
	fail "planet family lacks 65 + 65/24"
data "$tmp/spec/family_pp.dat" | awk '$2 == 63 || $2 == 66 { n++ } END { exit n < 2 }' ||
	fail "planet-pass comb lacks 63 and 66"
# the ring sensor's windowed path: 63 and 66 outweigh the mesh line itself (docs/theory.md section 3)
data "$tmp/spec/spectrum.dat" | awk '$1 == 65 { m = $2 } $1 == 63 || $1 == 66 { if ($2 > s) s = $2 }
	END { exit !(s > m) }' || fail "63/66 not above the mesh line"
# frequency axis: the mesh at 190.45 Hz
"$GW" plot spectrum "$tmp/spall.wav" -c "$tmp/a.conf" --frequency -o "$tmp/fspec.png" -d "$tmp/fspec"
expect_png "$tmp/fspec.png" 1000 600
data "$tmp/fspec/mesh.dat" | awk '$1 == 1 && $2 > 190.3 && $2 < 190.6 { f = 1 } END { exit !f }' ||
	fail "mesh frequency: $(cat "$tmp/fspec/mesh.dat")"

# --- signal: planet fault period Zp / f_m = 0.1260 s at 890 rpm, marks that far apart
"$GW" plot signal "$tmp/spall.wav" -o "$tmp/sig.png" -s 640x360 -d "$tmp/sig" --duration 0.5
expect_png "$tmp/sig.png" 640 360
grep -q "planet fault period 0\.1260" "$tmp/sig/period_planet.dat" || fail "planet period"
[ ! -e "$tmp/sig/period_sun.dat" ] || fail "spall recording: only the planet period by default"
data "$tmp/sig/period_planet.dat" | awk 'NR > 1 { d = $1 - p; if (d < 0.1259 || d > 0.1261) exit 1 } { p = $1 }
	END { exit NR < 3 }' || fail "planet marks not one period apart"
[ "$(data "$tmp/sig/signal.dat" | wc -l)" -eq 12800 ] || fail "0.5 s at 25.6 kHz is 12800 samples"
"$GW" plot signal "$tmp/spall.wav" -o "$tmp/sig2.png" -d "$tmp/sig2" --fault sun,ring
grep -q "sun fault period 0\.0280" "$tmp/sig2/period_sun.dat" || fail "sun period 1/35.71 Hz"
grep -q "ring fault period 0\.11376" "$tmp/sig2/period_ring.dat" || fail "ring period 1/8.79 Hz"
"$GW" plot signal "$tmp/spall.wav" -o "$tmp/sig3.png" -d "$tmp/sig3" --fault none
[ -s "$tmp/sig3.png" ] && [ -z "$(ls "$tmp/sig3"/period_* 2>/dev/null)" ] || fail "--fault none: marks"
st=0; "$GW" plot signal "$tmp/spall.wav" -o "$tmp/x.png" --fault none,sun 2>"$tmp/e" || st=$?
[ $st -eq 2 ] && grep -q "comma-separated, or none; got 'none,sun'" "$tmp/e" || fail "--fault none,sun: $st"

# --- tsa: 1024 samples per carrier revolution; McFadden's averages of 3 planets and the sun
"$GW" plot tsa "$tmp/spall.wav" -o "$tmp/tsa.png" -s 700x700 -d "$tmp/tsa"
expect_png "$tmp/tsa.png" 700 700
[ "$(data "$tmp/tsa/tsa.dat" | wc -l)" -eq 1024 ] || fail "tsa rows"
data "$tmp/tsa/tsa.dat" | awk 'NF != 2 { exit 1 }' || fail "tsa columns: angle, TSA"
[ "$(data "$tmp/tsa/planets.dat" | wc -l)" -eq 512 ] || fail "planet average rows"
data "$tmp/tsa/planets.dat" | awk 'NF != 5 { exit 1 } { for (c = 2; c <= 5; c++) if ($c != 0) nz[c]++ }
	END { for (c = 2; c <= 5; c++) if (nz[c] < 500) exit 1 }' ||
	fail "planet averages: angle, 3 planets and the sun, each filled"

# --- ordermap of a run-up: rows at increasing speed between 200 and 1000 rpm
"$GW" plot ordermap "$tmp/runup.wav" -c "$tmp/a.conf" -o "$tmp/om.png" -s 600x400 -d "$tmp/om" --orders 0:150
expect_png "$tmp/om.png" 600 400
data "$tmp/om/ordermap.dat" | awk 'NF == 3 { print $1 }' | uniq > "$tmp/om.rpm"
[ "$(wc -l < "$tmp/om.rpm")" -ge 8 ] || fail "ordermap rows: $(wc -l < "$tmp/om.rpm")"
sort -n -c "$tmp/om.rpm" || fail "ordermap rows not in increasing speed"
awk '$1 < 200 || $1 > 1000 { exit 1 }' "$tmp/om.rpm" || fail "row speed out of the ramp"
data "$tmp/om/ordermap.dat" | awk 'NF == 3 && ($2 > 150 || $2 <= 0) { exit 1 }' || fail "orders beyond 0:150"

# --- tvms: drops only on the spalled flank's mesh (the planar model's default: the ring side,
# R-P1, as the seed)
"$GW" plot tvms "$tmp/tvms.csv" -o "$tmp/tvms.png" -s 600x600 -d "$tmp/tvms" --duration 0.3
expect_png "$tmp/tvms.png" 600 600
head -2 "$tmp/tvms/tvms.dat" | grep -q "test_sun_p1_n_per_m drop" || fail "tvms header"
data "$tmp/tvms/tvms.dat" | awk '{ for (c = 3; c <= 13; c += 2) if ($c == 1) n[c]++ }
	END { exit !(n[9] > 0 && !n[3] && !n[5] && !n[7] && !n[11] && !n[13]) }' ||
	fail "defect drops expected on R-P1 only"

# --- trend from a real replay: the event log and a subscriber's capture
# (the planar model's spall: crest factor 3.6 against 2.5 healthy)
replay_conf "$tmp/d.conf" "$tmp/spall.wav" "[alarm.crest]" "feature = ring_a.crest" \
	"alert = 3.0" "danger = 3.3" "persist_blocks = 1"
"$GW" subscribe "ipc://$tmp/pub.sock" --json --until-final --timeout 30 > "$tmp/capture.jsonl" &
spid=$!
pids="$pids $spid"
gw_daemon_run "$tmp/d.conf" || fail "gearwatchd: $(cat "$tmp/d.err")"
wait "$spid" || fail "subscriber"
"$GW" plot trend "$tmp/state/events.jsonl" -o "$tmp/trend1.png" -s 640x400 -d "$tmp/tr1"
expect_png "$tmp/trend1.png" 640 400
data "$tmp/tr1/state.dat" | awk '$3 == 2 { f = 1 } END { exit !f }' || fail "danger in the event log trend"
grep -q "^# ring_a.crest:" "$tmp/tr1/trend_"*.dat || fail "alarm rules as default trend series"
"$GW" plot trend "$tmp/capture.jsonl" --stream-time -f ring_a.crest -f ring_a.kurtosis \
	-o "$tmp/trend2.png" -d "$tmp/tr2"
expect_png "$tmp/trend2.png" 1000 600
[ "$(data "$tmp/tr2/trend_0.dat" | wc -l)" -eq 2 ] || fail "two features messages expected"
data "$tmp/tr2/trend_0.dat" | awk '$2 < 3.3 || $1 < 2 || $1 > 6 { exit 1 }' ||
	fail "crest of the spall at stream times 2..6 s: $(cat "$tmp/tr2/trend_0.dat")"
data "$tmp/tr2/state.dat" | tail -n 1 | grep -q " 2$" || fail "final state danger"

# --- compare: identical recordings correlate to 1, spall vs healthy less; JSON and picture
"$GW" compare "$tmp/spall.wav" "$tmp/spall.wav" -c "$tmp/a.conf" --json > "$tmp/same.json"
"$GW" compare "$tmp/spall.wav" "$tmp/healthy.wav" -c "$tmp/a.conf" -o "$tmp/cmp.png" -s 900x700 \
	-d "$tmp/cmp" > "$tmp/cmp.txt"
expect_png "$tmp/cmp.png" 900 700
grep -Eq "^spectrum correlation \(dB, orders 0\.50-200\.00, 1597 bins\): r = 0\.[0-9]{4}$" "$tmp/cmp.txt" ||
	fail "compare text: $(cat "$tmp/cmp.txt")"
grep -Eq "^fault-family correlation \([0-9]+ lines, dB re mesh\): r = " "$tmp/cmp.txt" || fail "family line"
[ "$(data "$tmp/cmp/spectra.dat" | wc -l)" -eq 1597 ] || fail "spectra.dat rows"
$PY - "$tmp/same.json" "$tmp/cmp.txt" <<'PY'
import json, re, sys
j = json.load(open(sys.argv[1]))
assert abs(j["spectrum_correlation"] - 1) < 1e-12, j["spectrum_correlation"]
assert abs(j["family_correlation"] - 1) < 1e-12, j["family_correlation"]
assert j["orders"] == [0.5, 200.0] and j["spectrum_bins"] == 1597, j
assert j["measured"]["blocks"] == 2 and abs(j["measured"]["rpm"] - 890) < 1, j["measured"]
assert [f["family"] for f in j["families"]] == ["sun", "planet", "ring", "pp"], j["families"]
r = float(re.search(r"spectrum correlation .*: r = ([-0-9.]+)", open(sys.argv[2]).read()).group(1))
assert r < 0.9, r
PY

# --- usage and input errors: precise, non-zero
st=0; "$GW" plot spectrum 2>"$tmp/e" || st=$?; [ $st -eq 2 ] || fail "no input: exit $st"
st=0; "$GW" plot bogus "$tmp/spall.wav" -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 2 ] && grep -q "unknown kind 'bogus'" "$tmp/e" || fail "unknown kind: $st $(cat "$tmp/e")"
st=0; "$GW" plot spectrum "$tmp/spall.wav" 2>"$tmp/e" || st=$?
[ $st -eq 2 ] && grep -q "\-o OUT.png is required" "$tmp/e" || fail "no -o: $st"
st=0; "$GW" plot spectrum "$tmp/spall.wav" -o "$tmp/x.png" -s 10x10 2>"$tmp/e" || st=$?
[ $st -eq 2 ] && grep -q "\-\-size expects WxH" "$tmp/e" || fail "bad size: $st"
st=0; "$GW" plot spectrum "$tmp/nothing.wav" -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 1 ] && grep -qx "gearwatch plot: $tmp/nothing.wav: no such file" "$tmp/e" || fail "missing input: $st $(cat "$tmp/e")"
st=0; "$GW" plot spectrum "$tmp/spall.wav" -S nope -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 2 ] && grep -q "has no sensor 'nope'; it has: ring_a" "$tmp/e" || fail "bad sensor: $st $(cat "$tmp/e")"
printf 'time_s,a\n0,1\nzz\n' > "$tmp/bad.csv"
st=0; "$GW" plot tvms "$tmp/bad.csv" -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 1 ] && grep -q "bad.csv:3: expected 2 comma-separated numbers" "$tmp/e" || fail "bad csv: $st $(cat "$tmp/e")"
printf '{"wall_time_ms": 1}\nnot json\n' > "$tmp/bad.jsonl"
st=0; "$GW" plot trend "$tmp/bad.jsonl" -f x -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 1 ] && grep -q "bad.jsonl:2: not a JSON line" "$tmp/e" || fail "bad jsonl: $st $(cat "$tmp/e")"
[ ! -e "$tmp/x.png" ] || fail "a failed plot left a picture"
st=0; "$GW" compare "$tmp/spall.wav" 2>"$tmp/e" || st=$?; [ $st -eq 2 ] || fail "compare one input: $st"
echo "plot and compare: OK"
