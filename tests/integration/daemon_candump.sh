# gearwatchd replaying a candump -l log through the CAN decoder: CAN FD accel frames with a
# sequence counter, tacho pulse frames, 3 lost frames, unknown ids, error and bus-off frames;
# then a log with a malformed line, refused with FILE:LINE:COLUMN.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 12 --fault spall
$PY "$LIB/gen_candump.py" "$tmp/rec.wav" "$tmp/bus.log" --drop 300:3 --unknown 500 --errors 5 \
	--busoff 2
$PY "$LIB/gen_candump.py" "$tmp/rec.wav" "$tmp/bad.log" --bad-line 1234
conf() {
	cat <<EOF2
[daemon]
machine = canrig
[source]
type = candump
path = $1
realtime = false
rate = 25600
channels = 3
block_frames = 2048
[can]
accel_id = 0x100
tacho_id = 0x101
accel_channels = 2
sample_bytes = 2
byte_order = little
lsb_v = 0.00030517578125
tacho_mode = pulse
[analysis]
block_carrier_revs = 8
[sensor.ring_a]
channel = 0
sensitivity_mv_per_g = 101.3
[sensor.ring_b]
channel = 1
sensitivity_mv_per_g = 98.68
[tacho]
channel = 2
pulses_per_rev = 1
[publish]
endpoint = ipc://$tmp/pub.sock
wait_for_subscriber = 10
[state]
directory = $tmp/state
EOF2
}
conf "$tmp/bus.log" >"$tmp/g.conf"
"$GWD" --check-config --config "$tmp/g.conf" >/dev/null || fail "check-config refused"
gw_daemon_collect "$tmp/msgs.jsonl" -l "$tmp/err" "$tmp/g.conf"

$PY - "$tmp/msgs.jsonl" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
feats = [m["msg"] for m in msgs if m["topic"] == "features.canrig"]
final = msgs[-1]["msg"]
src = final["source"]
can = src["can"]
assert final["final"] and src["type"] == "candump", final
assert can["lost_frames"] == 3 and can["lost_samples"] == 45, can
assert can["unknown_ids"] == 41, can            # 20480 accel frames / 500, rounded up
assert can["error_frames"] == 7 and can["bus_off"] == 2, can
assert can["malformed"] == 0 and can["unmatched_pulses"] == 0, can
assert src["gaps"] == 1, src                      # the lost frames, nothing else
assert src["frames"] + can["lost_samples"] == 12 * 25600 // 15 * 15, src
assert can["pulses"] >= 175, can                  # 890 rpm for 12 s, once per rev
# the gap is at 0.18 s: tracking restarts after it, then 11.8 s = 4.3 blocks of 8 carrier revs
assert final["processing"]["pipeline_gaps"] == 1, final["processing"]
assert len(feats) == 4, len(feats)
for f in feats:
    assert f["block"]["t_start_s"] > 0.17, f["block"]
    assert abs(f["rpm"]["mean"] - 890) < 4.5, f["rpm"]
    assert f["features"]["ring_a.kurtosis"] > 6, f["features"]["ring_a.kurtosis"]
print("candump replay: OK")
PYEOF

conf "$tmp/bad.log" >"$tmp/bad.conf"
conf_set "$tmp/bad.conf" publish wait_for_subscriber 0
if gw_daemon_run "$tmp/bad.conf"; then
	fail "a malformed log line was accepted"
fi
grep -q "$tmp/bad.log:1234:25: expected the end of the line after the frame" "$tmp/bad.err" ||
	fail "no FILE:LINE:COLUMN message: $(cat "$tmp/bad.err")"
echo "malformed log refused: OK"
