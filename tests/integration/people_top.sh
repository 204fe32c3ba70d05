#!/bin/sh
# gearwatch top under tmux (80x24): it shows a spalled-planet replay's machine, speed,
# operating state and danger state (in red), the component lines, the levels of each sensor,
# the alarm and the counters, and quits on q.
. tests/integration/lib/common.sh

command -v tmux >/dev/null || fail "tmux is not installed (Debian package tmux)"
st=0; "$GW" top </dev/null >"$tmp/notty" 2>&1 || st=$?
[ $st -eq 2 ] && grep -q "needs a terminal" "$tmp/notty" || fail "top without a terminal: $st"
$PY "$LIB/gen_recording.py" "$tmp/spall.wav" --seconds 12 --fault spall
# a baseline the daemon and top both read from [baseline]: top's dB over baseline is then the
# family level minus these numbers (the planet family only: sun and ring show "-")
cat >"$tmp/baseline.json" <<'JSON'
{ "features": { "ring_a.sb_planet_db": -30.0, "ring_b.sb_planet_db": -30.0 } }
JSON
replay_conf "$tmp/top.conf" "$tmp/spall.wav" "[baseline]" "path = $tmp/baseline.json"
tm() { tmux -S "$tmp/tmux.sock" "$@"; }
screen() { tm capture-pane -p -t gw; }
# wait_screen PATTERN SECONDS: until the pane shows PATTERN (grep -E)
wait_screen() {
	i=0
	until screen | grep -Eq "$1"; do
		i=$((i + 1))
		[ "$i" -gt $(($2 * 10)) ] && { screen >&2; fail "timeout waiting for '$1' on screen"; }
		sleep 0.1
	done
}
cleanup_tmux() { tm kill-server 2>/dev/null || true; }
trap 'cleanup_tmux; cleanup' EXIT

tm -f /dev/null new-session -d -s gw -x 80 -y 24 \
	"TERM=tmux-256color $GW top --config $tmp/top.conf ipc://$tmp/pub.sock; echo TOP-EXIT=\$?; sleep 30"
wait_screen "gearwatch top" 5
screen | grep -q "no message yet" || fail "before the daemon: $(screen)"

gw_daemon_run -l "$tmp/daemon.err" "$tmp/top.conf" ||
	fail "gearwatchd exit $?: $(cat "$tmp/daemon.err")"
# the final status message closes the replay
wait_screen "block [0-9]+  stopped" 5
screen > "$tmp/screen.txt"
cat "$tmp/screen.txt"
s="$tmp/screen.txt"
[ "$(wc -l < "$s")" -le 24 ] || fail "more than 24 lines"
awk 'length($0) > 80 { exit 1 }' "$s" || fail "a line is wider than 80 columns"
grep -Eq "machine testrig +state +danger" "$s" || fail "machine / state line"
grep -Eq "rpm +8(89|90)\.[0-9]" "$s" || fail "rpm of the replay"
grep -Eq "^sun +-[0-9]+\.[0-9] " "$s" || fail "sun line with its family level"
grep -Eq "^planets \(family\) +-[0-9]+\.[0-9] +\+[0-9]+\.[0-9]" "$s" || fail "planet family line"
awk '/^planets \(family\)/ { d = $4 - ($3 + 30); if (d < -0.11 || d > 0.11) exit 1 }' "$s" ||
	fail "dB over baseline is not the level minus the baseline's -30 dB"
grep -Eq "^sun +-[0-9]+\.[0-9] +- *$" "$s" || fail "sun has no baseline: -"
for p in 1 2 3; do grep -Eq "^  planet $p +- +-" "$s" || fail "planet $p line (no per-planet data: -)"; done
grep -Eq "^ring +-[0-9]" "$s" || fail "ring line"
grep -Eq " danger +\(was ok\) ring_a\.kurtosis=10\.[0-9]" "$s" || fail "alarm line"
[ "$(grep -c "^ [0-9:]\{8\} " "$s")" -eq 1 ] || fail "one alarm change expected"
grep -Eq "features 4 levels 12 status [0-9]+ alarm [0-9]+ +lost 0" "$s" || fail "message counters"
# the levels of the last second, per sensor, and the operating state beside the speed
grep -Eq "rpm +8(89|90)\.[0-9] steady +block" "$s" || fail "operating state"
grep -Eq "^levels +rms m/s2 +peak +crest +kurt +vel mm/s +t 12\.0 s" "$s" || fail "levels header"
for sensor in ring_a ring_b; do
	grep -Eq "^$sensor +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ *$" "$s" || fail "$sensor levels line"
done
grep -Eq "data gaps 0 +lost frames 0 +xruns 0 +dropped blocks 0\+0" "$s" || fail "gap counters"
# the state in red (SGR 41 background) as tmux renders it
tm capture-pane -p -e -t gw | grep "state" | grep -q "41m" || fail "danger is not red"

# the daemon again: top stays connected, sees the sequence start again and counts a restart
rm -rf "$tmp/state"
gw_daemon_run -l "$tmp/daemon.err" "$tmp/top.conf" ||
	fail "gearwatchd (second run) exit $?: $(cat "$tmp/daemon.err")"
wait_screen "features 8 levels 24 status [0-9]+ alarm [0-9]+ +lost 0 +restarts 1" 5
wait_screen "state +danger" 5

tm send-keys -t gw q
wait_screen "TOP-EXIT=0" 3
echo "top under tmux: OK"
