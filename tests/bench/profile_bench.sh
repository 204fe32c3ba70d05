#!/bin/sh
# Where gearwatchd's time goes, by stage of the pipeline: a replay of 4 channels at 51.2 kHz
# (3 accelerometers + tacho, 890 rpm, a planet spall), realtime = false, timed natively (CPU
# seconds, best of 3), then once under valgrind --tool=callgrind; tests/bench/cgstages.py
# charges every instruction to the innermost stage on its call chain and shares the native CPU
# time out in proportion. Figures only.
# The state directory keeps its FFTW wisdom (fftw-wisdom, fftwf-wisdom) from run to run and
# loses everything else: the steady case of a daemon that has run before, whose start-up
# rebuilds its FFT plans from the wisdom instead of planning them (the first native run
# plans and writes it; the best of 3 and the callgrind run have it).
# GW_PROFILE_SECONDS (default 60) sets the recording length.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
secs=${GW_PROFILE_SECONDS:-60}
PY=/usr/bin/python3
command -v valgrind >/dev/null || { echo "profile_bench: valgrind not installed"; exit 0; }
tmp=$(mktemp -d /tmp/gw-profile.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
$PY tests/integration/lib/gen_recording.py "$tmp/rec.wav" --seconds "$secs" --rate 51200 \
	--accels 3 --channels 4 --fault spall
cat >"$tmp/fast.conf" <<EOF2
[source]
type = replay
path = $tmp/rec.wav
realtime = false
[publish]
endpoint = ipc://$tmp/pub.sock
[state]
directory = $tmp/state
EOF2
fresh_state() {
	[ -d "$tmp/state" ] || return 0
	find "$tmp/state" -mindepth 1 ! -name fftw-wisdom ! -name fftwf-wisdom -exec rm -rf {} +
}
best=
for i in 1 2 3; do
	fresh_state
	/usr/bin/time -f "%U %S" -o "$tmp/t" "$build/gearwatchd" --config "$tmp/fast.conf" \
		2>"$tmp/err" || { cat "$tmp/err"; exit 1; }
	c=$(awk '{ print $1 + $2 }' "$tmp/t")
	best=$($PY -c "b = '$best'; print(min(float(b), $c) if b else $c)")
done
fresh_state
[ -s "$tmp/state/fftw-wisdom" ] || { echo "profile_bench: no FFTW wisdom after a run"; exit 1; }
valgrind --tool=callgrind --separate-callers=40 --dump-line=no --compress-strings=no \
	--compress-pos=no --callgrind-out-file="$tmp/cg.out" \
	"$build/gearwatchd" --config "$tmp/fast.conf" >/dev/null 2>"$tmp/vg.err" ||
	{ tail "$tmp/vg.err"; exit 1; }
frames=$((secs * 51200))
echo "gearwatchd replay profile: $secs s of 4 channels x 51.2 kHz (3 accelerometers + tacho), realtime = false, default 48 carrier revs/block"
$PY -c "print('  native: %.3f s CPU (best of 3), %.0f x real time, %.1f ns per frame of 4 channels' % ($best, $secs / $best, $best * 1e9 / $frames))"
$PY tests/bench/cgstages.py "$tmp/cg.out" "$best" "$frames" 4
