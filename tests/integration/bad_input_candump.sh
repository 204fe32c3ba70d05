# candump logs whose time misbehaves, replayed by gearwatchd in real time (paced by the log's
# timestamps, as canplayer does): time going backwards must not stall or lose frames; a jump
# far ahead (a corrupted timestamp) must not hang the daemon for the length of the jump.
# Malformed lines, gaps, unknown ids and error frames through gearwatchd are in
# daemon_candump.sh; the lines one by one in tests/unit/test_bad_candump.c.
. tests/integration/lib/common.sh

# Known bugs: none at the moment (a forward jump once stalled the replay for its length).
# A listed one is an XFAIL; an XPASS fails so that the entry is removed once fixed.
known_bugs=" "
xfail=""

# 64 accel frames (classic CAN, one sample frame of 2 x int16 each) 1 ms apart from T0,
# sequence numbers from SEQ0: "(T) can0 100#SS E803 18FC"
frames() { # frames T0 SEQ0
	awk -v t0="$1" -v s0="$2" 'BEGIN { for (i = 0; i < 64; i++)
		printf "(%.6f) can0 100#%02XE80318FC\n", t0 + i * 0.001, (s0 + i) % 256 }'
}
conf() { # conf LOG: the shipped config replaying LOG in real time
	cp etc/gearwatch.conf "$tmp/c.conf"
	conf_set "$tmp/c.conf" source type candump
	conf_set "$tmp/c.conf" source path "$1"
	conf_set "$tmp/c.conf" source realtime true
	conf_set "$tmp/c.conf" source block_frames 64
	conf_set "$tmp/c.conf" source rate 1000
	conf_set "$tmp/c.conf" publish endpoint "$gw_endpoint"
	conf_set "$tmp/c.conf" state directory "$tmp/state"
}
run() { # run NAME LOG SECONDS: gearwatchd must end by itself within SECONDS
	conf "$2"
	rc=0
	start=$(date +%s)
	timeout "$3" "$GWD" --config "$tmp/c.conf" 2>"$tmp/$1.err" || rc=$?
	echo "$1: exit $rc after $(($(date +%s) - start)) s"
	if [ "$rc" -ne 0 ]; then
		case $known_bugs in
		*" $1 "*) xfail="$xfail $1" ;;
		*) fail "$1: gearwatchd exit $rc (124: still running after $3 s): $(cat "$tmp/$1.err")" ;;
		esac
	fi
	grep -q "stopped (end of input)" "$tmp/$1.err" || case $known_bugs in
		*" $1 "*) ;;
		*) fail "$1: no end of input: $(cat "$tmp/$1.err")" ;;
	esac
	rm -rf "$tmp/state"
}

# backwards: 64 frames at t = 1000 s, then 64 more at t = 10 s (990 s in the past)
{ frames 1000 0; frames 10 64; } >"$tmp/back.log"
run back "$tmp/back.log" 20
# every frame of both halves delivered: 128 sample frames at 1000 Hz
grep -q "stopped (end of input) after 0.128 s of stream" "$tmp/back.err" ||
	fail "back: frames lost: $(cat "$tmp/back.err")"
# forward jump: 64 frames at 1 s, 64 at 1e6 s
{ frames 1 0; frames 1000000 64; } >"$tmp/jump.log"
run jump "$tmp/jump.log" 5
grep -q "stopped (end of input) after 0.128 s of stream" "$tmp/jump.err" ||
	fail "jump: frames lost: $(cat "$tmp/jump.err")"

for x in $xfail; do echo "XFAIL (known bug): $x"; done
for x in $known_bugs; do
	case "$xfail " in *" $x "*) ;; *) fail "$x: XPASS, remove it from known_bugs" ;; esac
done
