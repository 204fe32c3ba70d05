# Shared by the gearwatchd integration tests: a temp dir removed at exit, the binaries, the
# Python with Debian's modules, and helpers. Everything listens on ipc:// in the temp dir.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
GWD=$build/gearwatchd
# GW_CLI: another build's gearwatch (make tsan: ThreadSanitizer is for gearwatchd's threads,
# and under it the simulator runs thirty times slower)
GW=${GW_CLI:-$build/gearwatch}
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

# wait_grep SECONDS FILE WHAT GREP-ARGS...: until grep -q GREP-ARGS FILE finds a line;
# else fail naming WHAT, with the file's contents
wait_grep() {
	_secs=$1 _file=$2 _what=$3
	shift 3
	i=0
	until grep -q "$@" "$_file" 2>/dev/null; do
		i=$((i + 1))
		[ "$i" -gt $((_secs * 20)) ] && fail "no $_what in $_file after $_secs s: $(cat "$_file" 2>/dev/null)"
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

# --- Running gearwatchd and a subscriber ---------------------------------------------------
# The endpoint replay_conf writes and gw_collect_start connects to. A test that publishes
# elsewhere sets it and writes it into its config (conf_set FILE publish endpoint ...).
gw_endpoint="ipc://$tmp/pub.sock"

# gw_running PID: PID is alive, not a zombie waiting to be reaped by wait
gw_running() {
	_gw_state=$(sed 's/.*) //; s/ .*//' "/proc/$1/stat" 2>/dev/null) || return 1
	[ -n "$_gw_state" ] && [ "$_gw_state" != Z ]
}

# free_tcp_port: a loopback TCP port that nothing listens on now (for a server under test
# that must be reached over TCP, not ipc://)
free_tcp_port() {
	$PY -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# rss_sample_start PID FILE: the VmRSS (kB) of PID every 0.2 s, one a line, into FILE while
# PID runs
rss_sample_start() {
	(
		while gw_running "$1"; do
			awk '$1 == "VmRSS:" { print $2 }' "/proc/$1/status" 2>/dev/null || true
			sleep 0.2
		done
	) >"$2" &
	pids="$pids $!"
}

# gw_daemon_start [-l LOG] [NAME=VALUE...] CONF [ARGS...]: gearwatchd --config CONF ARGS in
# the background, with NAME=VALUE in its environment and its stderr in LOG (default: CONF
# with .err for .conf). Sets gw_daemon_pid (gearwatchd's own pid: signals go straight to it),
# gw_daemon_log and gw_daemon_conf; the pid is killed at exit unless the test waited for it.
gw_daemon_start() {
	gw_daemon_log=
	if [ "${1:-}" = -l ]; then
		gw_daemon_log=$2
		shift 2
	fi
	gw_daemon_conf=
	for _gw_a; do
		case $_gw_a in *=*) ;; *) gw_daemon_conf=$_gw_a && break ;; esac
	done
	[ -n "$gw_daemon_conf" ] || fail "usage: gw_daemon_start [-l LOG] [NAME=VALUE...] CONF [ARGS...]"
	[ -n "$gw_daemon_log" ] || gw_daemon_log=${gw_daemon_conf%.conf}.err
	(
		while [ $# -gt 0 ]; do
			case $1 in *=*) export "${1?}" && shift ;; *) break ;; esac
		done
		_gw_conf=$1
		shift
		exec "$GWD" --config "$_gw_conf" "$@"
	) 2>"$gw_daemon_log" &
	gw_daemon_pid=$!
	pids="$pids $gw_daemon_pid"
}

# gw_daemon_wait [SECONDS]: waits (60 s unless told) for the daemon of gw_daemon_start to end
# and returns its exit status; still running then, it is killed and the test fails with its
# log.
gw_daemon_wait() {
	_gw_n=0
	while gw_running "$gw_daemon_pid"; do
		_gw_n=$((_gw_n + 1))
		if [ "$_gw_n" -gt $((${1:-60} * 20)) ]; then
			kill -TERM "$gw_daemon_pid" 2>/dev/null || true
			sleep 1
			kill -KILL "$gw_daemon_pid" 2>/dev/null || true
			fail "gearwatchd --config $gw_daemon_conf still running after ${1:-60} s: $(tail -n 20 "$gw_daemon_log")"
		fi
		sleep 0.05
	done
	wait "$gw_daemon_pid"
}

# gw_daemon_run [-t SECONDS] [-l LOG] [NAME=VALUE...] CONF [ARGS...]: gw_daemon_start, then
# gw_daemon_wait SECONDS (60 by default); returns gearwatchd's exit status.
gw_daemon_run() {
	_gw_t=60
	if [ "${1:-}" = -t ]; then
		_gw_t=$2
		shift 2
	fi
	gw_daemon_start "$@"
	gw_daemon_wait "$_gw_t"
}

# gw_daemon_stop [SIGNAL]: sends SIGNAL (TERM) to the daemon, then gw_daemon_wait; returns its
# exit status. A daemon that is no longer there to receive it fails the test.
gw_daemon_stop() {
	kill -"${1:-TERM}" "$gw_daemon_pid" ||
		fail "gearwatchd --config $gw_daemon_conf had ended before SIG${1:-TERM}: $(tail -n 20 "$gw_daemon_log")"
	gw_daemon_wait
}

# gw_daemon_ready FILE [SECONDS]: waits (10 s) for FILE that the running daemon makes (its
# event log, its control socket); fails with the daemon's log if it ends before or the time
# runs out.
gw_daemon_ready() {
	_gw_n=0
	while [ ! -e "$1" ]; do
		gw_running "$gw_daemon_pid" ||
			fail "gearwatchd ended before $1 appeared: $(tail -n 20 "$gw_daemon_log")"
		_gw_n=$((_gw_n + 1))
		[ "$_gw_n" -gt $((${2:-10} * 20)) ] &&
			fail "no $1 after ${2:-10} s: $(tail -n 20 "$gw_daemon_log")"
		sleep 0.05
	done
}

# gw_collect_start OUT [collect.py OPTIONS...]: lib/collect.py subscribed to $gw_endpoint,
# writing the messages to OUT (JSON lines); returns once it has subscribed (its --ready file
# OUT.ready), so that a daemon started next misses nothing. Sets gw_collect_pid, killed at exit
# unless waited for.
gw_collect_start() {
	_gw_out=$1
	shift
	rm -f "$_gw_out.ready"
	$PY "$LIB/collect.py" "$gw_endpoint" "$_gw_out" --ready "$_gw_out.ready" "$@" &
	gw_collect_pid=$!
	pids="$pids $gw_collect_pid"
	wait_file "$_gw_out.ready" 10
}

# gw_collect_wait: waits for the last subscriber gw_collect_start started and returns its exit
# status (1: a malformed message).
gw_collect_wait() {
	wait "$gw_collect_pid"
}

# gw_daemon_collect OUT [-t SECONDS] [-l LOG] [NAME=VALUE...] CONF [ARGS...]: the run most
# tests make: a subscriber writing OUT until the final status, gearwatchd run to its end
# (within SECONDS, 60 by default), both exiting 0; the test fails with the log otherwise.
gw_daemon_collect() {
	_gw_co=$1
	shift
	_gw_ct=60
	if [ "${1:-}" = -t ]; then
		_gw_ct=$2
		shift 2
	fi
	gw_collect_start "$_gw_co" --until-final --timeout "$_gw_ct"
	gw_daemon_start "$@"
	gw_daemon_wait "$_gw_ct" || fail "gearwatchd --config $gw_daemon_conf exit $?: $(cat "$gw_daemon_log")"
	gw_collect_wait || fail "the subscriber writing $_gw_co failed (exit $?)"
}
