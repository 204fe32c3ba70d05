#!/bin/sh
# gearwatchd under a flood of its publish port (tcp on 127.0.0.1), growing: level k sends k
# times the flood of tests/integration/fault_flood.sh (an XSUB peer with 5000 random
# subscriptions of up to 300 bytes, another with 1000 short ones, 300 garbage connections,
# 200 silent ones) and a SUB that never reads, during a paced replay of 4 channels at
# 51.2 kHz with 8-revolution blocks. Level 0 is the same run without the flood. For each:
# what processing lost, what a well-behaved subscriber got, the daemon's CPU and peak RSS.
# Figures only, never a pass/fail on timing. GW_FLOOD_LEVELS (default "0 1 2 4 8"),
# GW_BENCH_PACED_SECONDS (default 20).
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
secs=${GW_BENCH_PACED_SECONDS:-20}
levels=${GW_FLOOD_LEVELS:-0 1 2 4 8}
tmp=$(mktemp -d /tmp/gw-flood-bench.XXXXXX)
pids=""
trap 'for p in $pids; do kill $p 2>/dev/null || true; done; rm -rf "$tmp"' EXIT
PY=/usr/bin/python3
LIB=$(pwd)/tests/integration/lib
$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds "$secs" --rate 51200 --accels 3 \
	--channels 4 --fault spall >/dev/null
hz=$(getconf CLK_TCK)
echo "gearwatchd under a publish-port flood: $secs s paced, 4 channels x 51.2 kHz, 8 carrier revs/block, $(nproc) cores"

for k in $levels; do
	port=$($PY -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
	ep="tcp://127.0.0.1:$port"
	rm -rf "$tmp/state" "$tmp/good.jsonl" "$tmp/ready"
	cat >"$tmp/g.conf" <<EOF
[source]
type = replay
path = $tmp/rec.wav
realtime = true
[analysis]
block_carrier_revs = 8
[publish]
endpoint = $ep
wait_for_subscriber = 10
status_interval_s = 0.5
[state]
directory = $tmp/state
EOF
	$PY "$LIB/collect.py" "$ep" "$tmp/good.jsonl" --until-final --timeout $((secs + 60)) \
		--ready "$tmp/ready" &
	cpid=$!
	pids="$pids $cpid"
	while [ ! -e "$tmp/ready" ]; do sleep 0.05; done
	"$build/gearwatchd" --config "$tmp/g.conf" 2>"$tmp/d.err" &
	dpid=$!
	pids="$pids $dpid"
	t0=$(cut -d' ' -f22 "/proc/$dpid/stat")
	fpids=""
	if [ "$k" -gt 0 ]; then
		sleep 2
		$PY "$LIB/flood.py" "$ep" --subs $((5000 * k)) --garbage $((300 * k)) \
			--idle $((200 * k)) --stuck --hold $((secs - 5)) >/dev/null &
		fpids="$!"
		$PY "$LIB/flood.py" "$ep" --subs $((1000 * k)) --sub-len 40 --seed 2 \
			--hold $((secs - 5)) >/dev/null &
		fpids="$fpids $!"
		pids="$pids $fpids"
	fi
	# CPU and peak RSS just before the end (the process is gone after it)
	cpu=0 rss=0 up=0
	while kill -0 "$dpid" 2>/dev/null; do
		if s=$(cut -d' ' -f14,15 "/proc/$dpid/stat" 2>/dev/null) &&
			r=$(awk '/VmHWM/ {print $2}' "/proc/$dpid/status" 2>/dev/null) && [ -n "$r" ]; then
			set -- $s
			cpu=$(($1 + $2)) rss=$r up=$(awk '{print $1}' /proc/uptime)
		fi
		sleep 0.2
	done
	wait "$dpid" || { cat "$tmp/d.err"; exit 1; }
	wait "$cpid" || true
	for p in $fpids; do wait "$p" || true; done
	$PY - "$tmp/good.jsonl" "$k" "$cpu" "$hz" "$up" "$t0" "$rss" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
k, cpu, hz, up, t0, rss = (int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]),
                           float(sys.argv[5]), int(sys.argv[6]), int(sys.argv[7]))
final = msgs[-1]["msg"]
src, pub = final["source"], final["publish"]
status = [m["recv_s"] for m in msgs if m["topic"].startswith("status.")]
worst = max(b - a for a, b in zip(status, status[1:]))
missed = 0
for kind in ("status.", "features.", "alarm."):
    seqs = [m["msg"]["seq"] for m in msgs if m["topic"].startswith(kind)]
    missed += sum(b - a - 1 for a, b in zip(seqs, seqs[1:]))
got = sum(1 for m in msgs if m["topic"].startswith("features."))
wall = up - t0 / hz
what = ("no flood" if k == 0 else
        "x%d (%d+%d subscriptions, %d garbage, %d silent, 1 stuck)"
        % (k, 5000 * k, 1000 * k, 300 * k, 200 * k))
print("  %s: lost frames %d, gaps %d, analysis blocks %d (subscriber got %d, missed %d "
      "messages, status at most %.2f s apart); refused %d subscriptions, every connection "
      "closed %d + %d times; CPU %.1f %% of one core, peak RSS %.1f MiB"
      % (what, src["lost_frames"], src["gaps"], pub["features"], got, missed, worst,
         pub["refused_subscriptions"]["foreign"],
         pub["connections"]["closed_all"]["connections"],
         pub["connections"]["closed_all"]["refused_subscriptions"],
         100.0 * cpu / hz / wall, rss / 1024))
PYEOF
done
