#!/bin/sh
# One gearwatch bridge carrying N machines into a local mosquitto: a test publisher speaking
# the daemon's protocol (tests/bench/bridge_pub.py: per machine a levels and a status message
# a second, a features message every 5 s, spread over the second) on one ZeroMQ endpoint, the
# bridge, the broker and a paho subscriber (bridge_sub.py) on this machine. For each N: the
# message rate, what the subscriber got (levels lost or repeated by seq), the end-to-end
# latency of the levels (publisher to subscriber), the bridge's and the broker's CPU share of
# one core and the bridge's peak RSS; then the largest N without loss. Figures only, never a
# pass/fail. GW_BRIDGE_N (default "10 100 500 1000 2000 4000"), GW_BRIDGE_SECONDS (default 15).
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
ns=${GW_BRIDGE_N:-10 100 500 1000 2000 4000}
secs=${GW_BRIDGE_SECONDS:-15}
tmp=$(mktemp -d /tmp/gw-bridge-bench.XXXXXX)
pids=""
trap 'for p in $pids; do kill $p 2>/dev/null || true; done; rm -rf "$tmp"' EXIT
PY=/usr/bin/python3
B=$(pwd)/tests/bench
hz=$(getconf CLK_TCK)
cpu_ticks() { awk '{ print $14 + $15 }' "/proc/$1/stat" 2>/dev/null || echo 0; }
echo "gearwatch bridge carrying N machines into mosquitto $(/usr/sbin/mosquitto -h 2>/dev/null | sed -n 's/^mosquitto version //p'): $secs s each, $(nproc) cores, everything on this machine"
printf '%6s %8s %9s %6s %5s %9s %9s %9s %8s %8s %8s\n' N "msg/s" levels lost dup "p50 ms" "p99 ms" "max ms" "bridge%" "broker%" "RSS MB"
best=0
for n in $ns; do
	port=$($PY -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
	rm -rf "$tmp/run"
	mkdir -p "$tmp/run"
	printf 'user root\nlistener %s 127.0.0.1\nallow_anonymous true\nmax_queued_messages 1000000\n' "$port" >"$tmp/run/mosq.conf"
	/usr/sbin/mosquitto -c "$tmp/run/mosq.conf" >"$tmp/run/mosq.log" 2>&1 &
	mosq=$!
	pids="$pids $mosq"
	cat >"$tmp/run/g.conf" <<EOF
[mqtt]
host = 127.0.0.1
port = $port
site = bench
[bridge]
state_directory = $tmp/run/bridge
endpoints = ipc://$tmp/run/pub.sock
EOF
	sleep 0.3
	$PY "$B/bridge_sub.py" "$port" "$tmp/run/ready" "$tmp/run/stop" >"$tmp/run/sub.json" &
	sub=$!
	pids="$pids $sub"
	i=0
	while [ ! -e "$tmp/run/ready" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
	"$build/gearwatch" bridge --config "$tmp/run/g.conf" 2>"$tmp/run/bridge.err" &
	br=$!
	pids="$pids $br"
	$PY "$B/bridge_pub.py" "ipc://$tmp/run/pub.sock" "$n" "$secs" >"$tmp/run/pub.json" &
	pub=$!
	pids="$pids $pub"
	sleep 1
	c0=$(cpu_ticks $br) m0=$(cpu_ticks $mosq) rss=0
	t0=$(date +%s.%N)
	while kill -0 $pub 2>/dev/null; do
		r=$(awk '$1 == "VmHWM:" { print $2 }' /proc/$br/status 2>/dev/null || echo 0)
		[ "${r:-0}" -gt "$rss" ] && rss=$r
		sleep 0.5
	done
	c1=$(cpu_ticks $br) m1=$(cpu_ticks $mosq)
	t1=$(date +%s.%N)
	# what is still in the spool goes out before the count
	i=0
	while [ $i -lt 100 ]; do
		left=$($PY -c "import json; print(json.load(open('$tmp/run/bridge/status.json'))['mqtt']['spooled'])" 2>/dev/null || echo 1)
		[ "$left" = 0 ] && break
		sleep 0.1
		i=$((i + 1))
	done
	sleep 0.5
	touch "$tmp/run/stop"
	wait $sub || true
	kill $br 2>/dev/null || true
	wait $br || true
	kill $mosq 2>/dev/null || true
	wait $mosq 2>/dev/null || true
	$PY - "$tmp/run/pub.json" "$tmp/run/sub.json" "$n" "$c0" "$c1" "$m0" "$m1" "$t0" "$t1" "$hz" "$rss" "$secs" >"$tmp/run/line" <<'PYEOF'
import json, sys
pub = json.load(open(sys.argv[1]))["sent"]
sub = json.load(open(sys.argv[2]))
n, c0, c1, m0, m1, t0, t1, hz, rss, secs = (float(x) for x in sys.argv[3:13])
wall = t1 - t0
got = sub["counts"].get("levels", 0)
lost = pub["levels"] - got + sub["dup"] if got < pub["levels"] else sub["lost"]
print("%6d %8.0f %9s %6d %5d %9s %9s %9s %8.1f %8.1f %8.1f %d" % (
    n, sum(pub.values()) / secs, "%d/%d" % (got, pub["levels"]), pub["levels"] - got + 0 if got <= pub["levels"] else 0,
    sub["dup"], sub["lat_p50"], sub["lat_p99"], sub["lat_max"],
    100 * (c1 - c0) / hz / wall, 100 * (m1 - m0) / hz / wall, rss / 1024,
    1 if got == pub["levels"] and sub["dup"] == 0 and sub["lost"] == 0 else 0))
PYEOF
	line=$(cat "$tmp/run/line")
	echo "${line% *}"
	[ "${line##* }" = 1 ] && best=$n
done
echo "largest N without loss or repeat: $best machines ($((best * 2)) messages a second and $((best / 5)) features messages)"
