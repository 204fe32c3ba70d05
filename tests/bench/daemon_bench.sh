#!/bin/sh
# gearwatchd figures for 4 channels at 51.2 kHz (3 accelerometers and the tacho):
#   replay throughput (x real time) and peak RSS, realtime = false;
#   CPU % of one core and latency (a block's last sample -> its features message) while
#   paced in real time. Figures only, never a pass/fail on timing.
# GW_BENCH_SECONDS (default 60) sets the recording length.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
secs=${GW_BENCH_SECONDS:-60}
paced=${GW_BENCH_PACED_SECONDS:-20}
tmp=$(mktemp -d /tmp/gw-bench.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
PY=/usr/bin/python3
$PY tests/integration/lib/gen_recording.py "$tmp/rec.wav" --seconds "$secs" --rate 51200 \
	--accels 3 --channels 4 --fault spall
conf() { # conf REALTIME BLOCK_REVS
	cat <<EOF2
[source]
type = replay
path = $tmp/rec.wav
realtime = $1
[analysis]
block_carrier_revs = $2
[publish]
endpoint = ipc://$tmp/pub.sock
[state]
directory = $tmp/state
EOF2
}
echo "gearwatchd benchmark: $secs s of 4 channels x 51.2 kHz (3 accelerometers + tacho), $(nproc) cores"

conf false 48 >"$tmp/fast.conf"
/usr/bin/time -f "%e %M %U %S" -o "$tmp/fast.time" "$build/gearwatchd" --config "$tmp/fast.conf" \
	2>"$tmp/fast.err" || { cat "$tmp/fast.err"; exit 1; }
read -r wall rss user sys <"$tmp/fast.time"
$PY -c "
w, r, u, s = $wall, $rss, $user, $sys
print('  replay, realtime = false, 48 carrier revs/block: %.1f x real time (%.2f s wall, %.2f s CPU), peak RSS %.1f MiB'
      % ($secs / w if w > 0 else float('inf'), w, u + s, r / 1024))"

# paced: CPU of the whole process over the run, latency from the daemon's own final status
for revs in 48 8; do
	conf true $revs >"$tmp/paced.conf"
	"$build/gearwatch" subscribe "ipc://$tmp/pub.sock" --json --topic status --until-final \
		--timeout $((paced + 30)) >"$tmp/status.jsonl" 2>/dev/null &
	spid=$!
	sleep 0.3
	"$build/gearwatchd" --config "$tmp/paced.conf" 2>"$tmp/paced.err" &
	dpid=$!
	t0=$(cut -d' ' -f22 "/proc/$dpid/stat")
	sleep "$paced"
	# CPU ticks (utime + stime) and the peak RSS of the daemon before it is stopped
	set -- $(cut -d' ' -f14,15,22 "/proc/$dpid/stat")
	user=$(($1)) sys=$(($2))
	rss=$(awk '/VmHWM/ {print $2}' "/proc/$dpid/status")
	up=$(awk '{print $1}' /proc/uptime)
	kill -TERM "$dpid"
	wait "$dpid" || true
	wait "$spid" || true
	hz=$(getconf CLK_TCK)
	wall=$($PY -c "print($up - $t0 / $hz)")
	user=$($PY -c "print($user / $hz)")
	sys=$($PY -c "print($sys / $hz)")
	$PY - "$tmp/status.jsonl" "$wall" "$user" "$sys" "$revs" "$rss" <<'PYEOF'
import json, sys
st = [json.loads(l) for l in open(sys.argv[1])][-1]
wall, user, sysc, revs = map(float, sys.argv[2:6])
lat = st["processing"]["latency_ms"]
print("  paced real time, %d carrier revs/block, %.1f s: CPU %.2f %% of one core, %d results, "
      "latency last sample -> features mean %.1f ms, max %.1f ms, peak RSS %.1f MiB "
      "(%s ring drops)"
      % (revs, wall, 100 * (user + sysc) / wall, st["processing"]["results"], lat["mean"],
         lat["max"], float(sys.argv[6]) / 1024, st["ring"]["dropped_blocks"]))
PYEOF
	rm -rf "$tmp/state"
done
