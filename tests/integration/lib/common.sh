# Shared by the gearwatchd integration tests: a temp dir removed at exit, the binaries, the
# Python with Debian's modules, and helpers. Everything listens on ipc:// in the temp dir.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
GWD=$build/gearwatchd
GW=$build/gearwatch
PY=/usr/bin/python3
LIB=$(pwd)/tests/integration/lib
tmp=$(mktemp -d /tmp/gw-test.XXXXXX)
pids=""
cleanup() {
	for p in $pids; do kill "$p" 2>/dev/null || true; done
	rm -rf "$tmp"
}
trap cleanup EXIT

fail() {
	echo "FAIL: $*" >&2
	exit 1
}

# wait_file FILE SECONDS: until FILE exists
wait_file() {
	i=0
	while [ ! -e "$1" ]; do
		i=$((i + 1))
		[ "$i" -gt $(($2 * 20)) ] && fail "timeout waiting for $1"
		sleep 0.05
	done
}

# replay_conf FILE RECORDING [extra lines...]: a replay config under $tmp
replay_conf() {
	out=$1
	rec=$2
	shift 2
	cat >"$out" <<CONF
[daemon]
machine = testrig
[source]
type = replay
path = $rec
realtime = false
block_frames = 2048
[analysis]
block_carrier_revs = 8
[publish]
endpoint = ipc://$tmp/pub.sock
wait_for_subscriber = 10
status_interval_s = 0.5
[state]
directory = $tmp/state
[alarm.kurtosis]
feature = ring_a.kurtosis
alert = 4
danger = 6
persist_blocks = 1
CONF
	for line in "$@"; do echo "$line" >>"$out"; done
}

# conf_set FILE SECTION KEY VALUE, conf_unset FILE SECTION KEY: see lib/conf.sh
. "$LIB/conf.sh"
