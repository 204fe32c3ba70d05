# gearwatchd's command line: --help, --check-config with good and bad files, usage errors,
# start-up errors with FILE:LINE and exit status 1.
. tests/integration/lib/common.sh

"$GWD" --help | grep -q "usage: gearwatchd" || fail "--help"
set +e
"$GWD" --bogus 2>/dev/null; [ $? -eq 2 ] || fail "unknown option must exit 2"
"$GWD" extra 2>/dev/null; [ $? -eq 2 ] || fail "extra argument must exit 2"
set -e

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 1
replay_conf "$tmp/good.conf" "$tmp/rec.wav"
"$GWD" --check-config --config "$tmp/good.conf" | grep -q "good.conf: configuration OK" ||
	fail "good config not OK"

expect() { # expect CONF MESSAGE: --check-config and a real start both refuse it
	set +e
	"$GWD" --check-config --config "$1" 2>"$tmp/err" >/dev/null
	rc=$?
	set -e
	[ "$rc" -eq 1 ] || fail "$1: --check-config exit $rc, expected 1"
	grep -qF -- "$2" "$tmp/err" || fail "$1: '$(cat "$tmp/err")' lacks '$2'"
	rc=0
	gw_daemon_run -t 20 -l "$tmp/err" "$1" || rc=$?
	[ "$rc" -eq 1 ] || fail "$1: start exit $rc, expected 1"
	grep -qF -- "$2" "$tmp/err" || fail "$1 start: '$(cat "$tmp/err")' lacks '$2'"
}
replay_conf "$tmp/c1.conf" "$tmp/rec.wav" "[source]"
expect "$tmp/c1.conf" "c1.conf:21: duplicate section [source] (first at line 3)"
replay_conf "$tmp/c2.conf" "$tmp/missing.wav"
expect "$tmp/c2.conf" "missing.wav: cannot read as a recording"
replay_conf "$tmp/c3.conf" "$tmp/rec.wav" "[sensor.extra]" "channel = 7" "sensitivity_mv_per_g = 100"
conf_set "$tmp/c3.conf" source channel_map config
printf '[tacho]\nchannel = 2\npulses_per_rev = 1\n' >>"$tmp/c3.conf"
rc=0
gw_daemon_run -t 20 -l "$tmp/err" "$tmp/c3.conf" || rc=$?
[ "$rc" -eq 1 ] || fail "channel beyond the file: exit $rc"
grep -qF "[sensor.extra] channel 7: recording $tmp/rec.wav has only 3 channels" "$tmp/err" ||
	fail "channel beyond the file: $(cat "$tmp/err")"
replay_conf "$tmp/c4.conf" "$tmp/rec.wav" "[baseline]" "path = $tmp/nobaseline.json"
expect "$tmp/c4.conf" "nobaseline.json:"
replay_conf "$tmp/c5.conf" "$tmp/rec.wav"
conf_set "$tmp/c5.conf" publish endpoint "ipc://$tmp/no/such/dir/pub.sock"
rc=0
gw_daemon_run -t 20 -l "$tmp/err" "$tmp/c5.conf" || rc=$?
[ "$rc" -eq 1 ] || fail "unbindable endpoint: exit $rc"
grep -qF "[publish] endpoint: cannot bind" "$tmp/err" || fail "endpoint: $(cat "$tmp/err")"
# without a journal on stderr every log line carries its syslog priority: <3> for errors
grep -qvE '^<[0-7]>gearwatchd: ' "$tmp/err" && fail "log line without <N> prefix: $(cat "$tmp/err")"
grep -q '^<3>gearwatchd: ' "$tmp/err" || fail "the error is not logged at priority 3"
printf '[source]\ntype = can\ninterface = vcan0\n[can]\naccel_channels = 4\n' >"$tmp/c6.conf"
expect "$tmp/c6.conf" "[can] accel_channels 4 exceeds [source] channels 3"
# a valid mapping gets as far as the socket: no AF_CAN in this kernel, or no such interface
printf '[source]\ntype = can\ninterface = gwnone0\n' >"$tmp/c7.conf"
rc=0
gw_daemon_run -t 20 -l "$tmp/err" "$tmp/c7.conf" || rc=$?
[ "$rc" -eq 1 ] || fail "CAN without a bus: exit $rc"
grep -qE "c7.conf: (\[source\] type = can: cannot create a CAN_RAW socket|\[source\] interface: no CAN interface 'gwnone0')" \
	"$tmp/err" || fail "CAN: $(cat "$tmp/err")"
echo "gearwatchd command line: OK"
