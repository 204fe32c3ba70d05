# sd_notify through a test NOTIFY_SOCKET: READY, STATUS, WATCHDOG while processing runs;
# with processing stalled (test hook GEARWATCHD_TEST_STALL_AFTER_BLOCKS) the watchdog is no
# longer fed although the loop is alive. A real-time replay, stopped with SIGTERM.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6 --fault none
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0

run() { # run NAME [ENV=VALUE]: 3 s of paced replay with a 200 ms watchdog
	$PY "$LIB/notify.py" "$tmp/notify.sock" "$tmp/$1.notify" --timeout 20 &
	npid=$!
	pids="$pids $npid"
	wait_file "$tmp/notify.sock" 10
	shift_env=${2:-X_UNUSED=1}
	gw_daemon_start -l "$tmp/$1.err" NOTIFY_SOCKET="$tmp/notify.sock" WATCHDOG_USEC=200000 \
		"$shift_env" "$tmp/g.conf"
	sleep 3
	gw_daemon_stop TERM || fail "$1: gearwatchd exit $? after SIGTERM: $(cat "$tmp/$1.err")"
	wait "$npid"
	rm -rf "$tmp/state"
}
run normal
run stalled GEARWATCHD_TEST_STALL_AFTER_BLOCKS=4

$PY - "$tmp" <<'PYEOF'
import sys
tmp = sys.argv[1]

def load(name):
    out = []
    for line in open("%s/%s.notify" % (tmp, name)):
        t, a = line.rstrip("\n").split("\t", 1)
        out.append((float(t), a))
    return out

for name in ("normal", "stalled"):
    n = load(name)
    names = [a for _, a in n]
    assert "READY=1" in names, names
    assert any(a.startswith("STATUS=running: state ok") for a in names), names
    assert names[-1] == "STOPPING=1", names[-1]
    ready = next(t for t, a in n if a == "READY=1")
    stop = n[-1][0]
    # the window from 1 s after READY=1 to the stop: the stall (4 blocks of 80 ms) is long past
    dogs = [t for t, a in n if a == "WATCHDOG=1" and ready + 1.0 <= t < stop]
    if name == "normal":
        # every 100 ms (half the 200 ms watchdog) when idle; a slow (sanitizer) build computing
        # an analysis block may skip some ticks, never all of them
        assert len(dogs) >= 4, (name, dogs)
    else:
        assert len(dogs) == 0, (name, dogs)
        assert any(a == "WATCHDOG=1" for a in names), "no watchdog before the stall"
    print(name, ": READY, STATUS, %d WATCHDOG in the window" % len(dogs))
PYEOF
