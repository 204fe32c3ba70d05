# gearwatchd --check-config against the input: the channel map checked against a replay
# file's channel count and a live source's [source] channels, each refusal naming the line and
# the input; a tacho threshold above an integer input's full scale warned about (the
# configuration stays valid), a float recording never.
. tests/integration/lib/common.sh

check() { # check CONF: --check-config's exit status, stderr in $tmp/err
	set +e
	"$GWD" --check-config --config "$1" >"$tmp/out" 2>"$tmp/err"
	rc=$?
	set -e
}

$PY "$LIB/gen_recording.py" "$tmp/f.wav" --seconds 1 --no-sidecar
$PY "$LIB/gen_recording.py" "$tmp/i.wav" --seconds 1 --format pcm16 --gain-v 10

# 1. the configuration's map beyond the file (channel_map = config: no sidecar)
replay_conf "$tmp/c1.conf" "$tmp/f.wav" "[sensor.ring_a]" "channel = 0" \
	"sensitivity_mv_per_g = 100" "[sensor.far]" "channel = 5" "sensitivity_mv_per_g = 100" \
	"[tacho]" "channel = 2" "pulses_per_rev = 1"
line=$(grep -n '^\[sensor.far\]' "$tmp/c1.conf" | cut -d: -f1)
check "$tmp/c1.conf"
[ "$rc" -eq 1 ] || fail "a sensor beyond the file accepted (exit $rc)"
grep -qxF "$tmp/c1.conf:$line: [sensor.far] channel 5: recording $tmp/f.wav has only 3 channels" \
	"$tmp/err" || fail "sensor beyond the file: $(cat "$tmp/err")"
# the start refuses it with the same words
rc=0
gw_daemon_run -t 20 -l "$tmp/err2" "$tmp/c1.conf" || rc=$?
[ "$rc" -eq 1 ] || fail "start: exit $rc"
grep -qF "[sensor.far] channel 5: recording $tmp/f.wav has only 3 channels" "$tmp/err2" ||
	fail "start: $(cat "$tmp/err2")"

replay_conf "$tmp/c2.conf" "$tmp/f.wav" "[sensor.ring_a]" "channel = 0" \
	"sensitivity_mv_per_g = 100" "[tacho]" "channel = 3" "pulses_per_rev = 1"
check "$tmp/c2.conf"
[ "$rc" -eq 1 ] || fail "a tacho beyond the file accepted (exit $rc)"
grep -qxF "$tmp/c2.conf: [tacho] channel 3: recording $tmp/f.wav has only 3 channels" "$tmp/err" ||
	fail "tacho beyond the file: $(cat "$tmp/err")"

# 2. a live source: [source] channels counts (the device is not opened)
cat >"$tmp/c3.conf" <<CONF
[source]
type = alsa
device = hw:CARD=nosuch,DEV=0
channels = 2
format = S16_LE
[sensor.ring_a]
channel = 0
sensitivity_mv_per_g = 100
[sensor.ring_b]
channel = 2
sensitivity_mv_per_g = 100
[tacho]
channel = 1
pulses_per_rev = 1
[state]
directory = $tmp/state
CONF
check "$tmp/c3.conf"
[ "$rc" -eq 1 ] || fail "a sensor beyond [source] channels accepted (exit $rc)"
grep -qxF "$tmp/c3.conf:9: [sensor.ring_b] channel 2: ALSA device 'hw:CARD=nosuch,DEV=0' has only 2 channels" \
	"$tmp/err" || fail "live source: $(cat "$tmp/err")"

# 3. the tacho threshold and the input's full scale: the sidecar's tacho (2.5 V) with the
# configuration's hysteresis (0.5 V) never crosses a 16-bit recording read at 2 V full scale
threshold_conf() { # threshold_conf RECORDING FULL_SCALE_V
	cat >"$tmp/c4.conf" <<CONF
[source]
type = replay
path = $1
full_scale_v = $2
[state]
directory = $tmp/state
CONF
}
threshold_conf "$tmp/i.wav" 2
check "$tmp/c4.conf"
[ "$rc" -eq 0 ] || fail "the warning made the configuration invalid: $(cat "$tmp/err")"
grep -qF "c4.conf: configuration OK" "$tmp/out" || fail "no OK: $(cat "$tmp/out")"
grep -qxF "warning: $tmp/c4.conf: [tacho] threshold_v 2.5 V + hysteresis_v 0.5 V is not below the input's full scale of 2 V ([source] full_scale_v): no pulse can cross it, and no block will be analysed" \
	"$tmp/err" || fail "no threshold warning: $(cat "$tmp/err")"
# the same at 10 V full scale, and a float recording (no full scale) at 2 V: no warning
threshold_conf "$tmp/i.wav" 10
check "$tmp/c4.conf"
[ "$rc" -eq 0 ] && [ ! -s "$tmp/err" ] || fail "10 V: $(cat "$tmp/err")"
$PY "$LIB/gen_recording.py" "$tmp/fs.wav" --seconds 1
threshold_conf "$tmp/fs.wav" 2
check "$tmp/c4.conf"
[ "$rc" -eq 0 ] && [ ! -s "$tmp/err" ] || fail "float recording warned: $(cat "$tmp/err")"
echo "check-config against the input: OK"
