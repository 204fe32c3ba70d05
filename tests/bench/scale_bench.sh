#!/bin/sh
# gearwatchd's scaling: recordings of N accelerometers and a tacho at 51.2 kHz (N = 1, 3, 4,
# 16, 32; the accelerometers of tests/integration/lib/gen_recording.py, 890 rpm, a planet spall,
# repeated over the channels), each replayed with realtime = false (x real time per channel,
# CPU seconds of the whole process, best of 3, peak RSS) and paced in real time (CPU % of one
# core, latency from a block's last sample to its features message as the daemon reports it,
# peak RSS; the paced runs go side by side, together well under one core); then the 4-channel
# recording with blocks of 8 to 96 carrier revolutions (x real time). Figures only.
# GW_SCALE_SECONDS (default 40) sets the recordings' length, GW_SCALE_PACED_SECONDS (20) the
# paced runs'.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
secs=${GW_SCALE_SECONDS:-40}
paced=${GW_SCALE_PACED_SECONDS:-20}
PY=/usr/bin/python3
tmp=$(mktemp -d /tmp/gw-scale.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

$PY - "$tmp" "$secs" <<'PYEOF'
import json, sys
sys.path.insert(0, "tests/integration/lib")
import numpy as np
import scipy.io.wavfile as wavfile
from gen_recording import signal, SENS

tmp, secs = sys.argv[1], float(sys.argv[2])
x = signal(secs, 51200, 890.0, "spall", n_accel=4)        # 4 accelerometers + tacho
for n in (1, 3, 4, 16, 32):
    cols = [x[:, k % 4] for k in range(n)] + [x[:, 4]]
    wavfile.write("%s/rec%d.wav" % (tmp, n), 51200, np.stack(cols, axis=1))
    chans = [{"name": "a%02d" % k, "kind": "accel", "sensitivity_mv_per_g": SENS[k % 4],
              "angle_deg": (90 * k) % 360} for k in range(n)]
    chans.append({"name": "tacho", "kind": "tacho", "pulses_per_rev": 1, "shaft": "input",
                  "threshold_v": 2.5})
    json.dump({"rate": 51200, "condition": "spall", "profile": "steady:890",
               "channels": chans}, open("%s/rec%d.json" % (tmp, n), "w"), indent=1)
PYEOF

conf() { # conf N REALTIME BLOCK_REVS DIR
	cat <<EOF2
[source]
type = replay
path = $tmp/rec$1.wav
realtime = $2
[analysis]
block_carrier_revs = $3
[publish]
endpoint = ipc://$4/pub.sock
[state]
directory = $4/state
EOF2
}

# replay N REVS: "best_cpu_s peak_rss_kib" over 3 runs
replay() {
	d="$tmp/r$1-$2"
	mkdir -p "$d"
	conf "$1" false "$2" "$d" >"$d/c.conf"
	best=
	rss=0
	for i in 1 2 3; do
		rm -rf "$d/state"
		/usr/bin/time -f "%U %S %M" -o "$d/t" "$build/gearwatchd" --config "$d/c.conf" \
			2>"$d/err" || { cat "$d/err" >&2; exit 1; }
		read -r u s m <"$d/t"
		best=$($PY -c "b = '$best'; c = $u + $s; print(min(float(b), c) if b else c)")
		rss=$m
	done
	echo "$best $rss"
}

echo "gearwatchd scaling: recordings of N accelerometers + tacho at 51.2 kHz, 890 rpm, $(nproc) cores"
echo "  replay, realtime = false, 48 carrier revs/block, $secs s (CPU of the whole process, best of 3, start-up included):"
for n in 1 3 4 16 32; do
	set -- $(replay "$n" 48)
	$PY -c "
n, c, r, s = $n, $1, $2, $secs
print('    %2d accelerometers + tacho: %6.3f s CPU, %6.0f x real time, %6.0f x real time per channel, peak RSS %5.1f MiB'
      % (n, c, s / c, s / c * n, r / 1024))"
done

echo "  paced real time, 48 carrier revs/block, $paced s, the four side by side:"
pids=
for n in 1 4 16 32; do
	d="$tmp/p$n"
	mkdir -p "$d"
	conf "$n" true 48 "$d" >"$d/c.conf"
	"$build/gearwatch" subscribe "ipc://$d/pub.sock" --json --topic status --until-final \
		--timeout $((paced + 30)) >"$d/status.jsonl" 2>/dev/null &
	echo $! >"$d/spid"
done
sleep 0.3
for n in 1 4 16 32; do
	d="$tmp/p$n"
	"$build/gearwatchd" --config "$d/c.conf" 2>"$d/err" &
	echo $! >"$d/dpid"
	cut -d' ' -f22 "/proc/$!/stat" >"$d/t0"
done
sleep "$paced"
hz=$(getconf CLK_TCK)
for n in 1 4 16 32; do
	d="$tmp/p$n"
	dpid=$(cat "$d/dpid")
	set -- $(cut -d' ' -f14,15 "/proc/$dpid/stat")
	echo "$1 $2 $(awk '/VmHWM/ {print $2}' "/proc/$dpid/status") $(awk '{print $1}' /proc/uptime)" >"$d/usage"
done
for n in 1 4 16 32; do
	d="$tmp/p$n"
	kill -TERM "$(cat "$d/dpid")"
	wait "$(cat "$d/dpid")" || true
	wait "$(cat "$d/spid")" || true
	read -r ut st rss up <"$d/usage"
	$PY - "$d/status.jsonl" "$n" "$ut" "$st" "$rss" "$up" "$(cat "$d/t0")" "$hz" <<'PYEOF'
import json, sys
st = [json.loads(l) for l in open(sys.argv[1])][-1]
n, ut, stime, rss, up, t0, hz = (float(v) for v in sys.argv[2:])
wall = up - t0 / hz
lat = st["processing"]["latency_ms"]
print("    %2d accelerometers + tacho: CPU %5.2f %% of one core, %d results, latency last sample -> "
      "features mean %.1f ms, max %.1f ms, peak RSS %5.1f MiB (%s ring drops)"
      % (n, 100 * (ut + stime) / hz / wall, st["processing"]["results"], lat["mean"], lat["max"],
         rss / 1024, st["ring"]["dropped_blocks"]))
PYEOF
done

echo "  block length, 4 accelerometers + tacho, realtime = false, $secs s:"
for revs in 8 16 48 96; do
	set -- $(replay 4 "$revs")
	$PY -c "
r, c, s = $revs, $1, $secs
print('    %2d carrier revs/block (%5.1f s at 890 rpm): %6.3f s CPU, %6.0f x real time' % (r, r * 81 / 16 / (890 / 60), c, s / c))"
done
