#!/bin/sh
# tools/seed-figures (make seed-figures) in its smoke form into a temp dir: the healthy
# steady pictures from 6 s recordings and every run-up picture; each a PNG of 1000 x 600
# (signature and IHDR), none missing, none left over; the planar model named in every
# recording it made; the numbers file the text's figures come from.
. tests/integration/lib/common.sh

png_size() {
	[ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "$1 is not a PNG"
	od -An -tu1 -j16 -N8 "$1" | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }'
}

SEED_FIG_SMOKE=1 SEED_FIG_WORK="$tmp/work" GW_BUILD=$build GW_CLI=$GW \
	timeout 60 tools/seed-figures "$tmp/img" > "$tmp/out" 2>&1 || fail "seed-figures: $(cat "$tmp/out")"
expected="seed-runup-ordermap.png seed-runup-ordermap10-healthy.png seed-runup-ordermap10.png
seed-runup-rms.png seed-runup-signal-healthy.png seed-runup-signal.png seed-sidebands-healthy.png
seed-signal-healthy.png seed-spectrum-healthy.png"
[ "$(ls "$tmp/img" | tr '\n' ' ')" = "$(echo $expected) " ] ||
	fail "pictures: $(ls "$tmp/img" | tr '\n' ' ')"
for f in $expected; do
	[ "$(png_size "$tmp/img/$f")" = "1000 600" ] || fail "$f is $(png_size "$tmp/img/$f")"
	[ "$(stat -c %s "$tmp/img/$f")" -gt 10000 ] || fail "$f is nearly empty"
done
for j in "$tmp/work"/*.json; do
	grep -q '"model": "planar"' "$j" || fail "$j: not the planar model"
done
grep -q "least-squares slope" "$tmp/work/data/runup-rms/rms.dat" || fail "run-up rms: no slope"
grep -q "^healthy strongest 129.0000 " "$tmp/work/numbers.txt" &&
	grep -q "^least-squares slope +[0-9.]* dB a decade of speed" "$tmp/work/numbers.txt" &&
	grep -q "^row [0-9]* rpm: " "$tmp/work/numbers.txt" || fail "numbers.txt: $(cat "$tmp/work/numbers.txt")"
grep -q "^seed-figures: 9 pictures in $tmp/img" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
echo "seed-figures: OK"
