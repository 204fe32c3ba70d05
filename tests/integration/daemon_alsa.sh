# gearwatchd capturing from ALSA through the file plugin (type file, slave.pcm null, infile
# raw S32_LE samples) in a private ALSA_CONFIG_PATH. The plugin does not pace and reads
# zeros after its file, so the daemon stops by frame count ([source] max_frames).
. tests/integration/lib/common.sh

frames=$((8 * 25600))
$PY "$LIB/gen_recording.py" "$tmp/in.raw" --seconds 8 --fault spall --format raw32 --gain-v 10
cat >"$tmp/asound.conf" <<EOF2
pcm.null { type null }
pcm.gwfile {
	type file
	slave.pcm null
	file "/dev/null"
	infile "$tmp/in.raw"
	format "raw"
}
EOF2
cat >"$tmp/g.conf" <<EOF2
[daemon]
machine = alsarig
[source]
type = alsa
device = gwfile
rate = 25600
channels = 3
format = S32_LE
period_frames = 512
buffer_frames = 4096
block_frames = 2048
; the plugin runs faster than real time: room for the whole capture, nothing dropped
ring_blocks = 128
max_frames = $frames
full_scale_v = 10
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
export ALSA_CONFIG_PATH="$tmp/asound.conf"
gw_daemon_collect "$tmp/msgs.jsonl" -l "$tmp/err" "$tmp/g.conf"

$PY - "$tmp/msgs.jsonl" "$frames" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
frames = int(sys.argv[2])
feats = [m["msg"] for m in msgs if m["topic"] == "features.alsarig"]
final = msgs[-1]["msg"]
assert final["final"] and final["source"]["type"] == "alsa", final
assert final["source"]["frames"] == frames, final["source"]   # stopped by frame count
assert final["source"]["xruns"] == 0 and final["ring"]["dropped_blocks"] == 0, final
assert final["source"]["rate_hz"] == 25600 and final["source"]["channels"] == 3, final
# 8 s = 23.4 carrier revolutions at 890 rpm: two blocks of 8
assert len(feats) == 2, len(feats)
for f in feats:
    assert abs(f["rpm"]["mean"] - 890) < 4.5, f["rpm"]
    assert f["features"]["ring_a.kurtosis"] > 6, f["features"]["ring_a.kurtosis"]
print("alsa file plugin: OK")
PYEOF

# Faults through the real recovery paths: an overrun at the 50th read (snd_pcm_recover,
# counted, a gap), a lost device at the 50th read (closed, reopened after the 0.5 s backoff
# while the daemon keeps running; the file plugin then reads its file from the start).
for fault in xrun lost; do
	rm -rf "$tmp/state"
	gw_daemon_collect "$tmp/$fault.jsonl" -l "$tmp/err" GEARWATCHD_TEST_ALSA_FAULT="$fault:50" \
		"$tmp/g.conf"
	$PY - "$tmp/$fault.jsonl" "$frames" "$fault" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
frames, fault = int(sys.argv[2]), sys.argv[3]
src = msgs[-1]["msg"]["source"]
assert msgs[-1]["msg"]["final"] and src["frames"] == frames, src
assert src["gaps"] == 1, src
if fault == "xrun":
    assert src["xruns"] == 1 and src["reopens"] == 0, src
else:
    assert src["xruns"] == 0 and src["reopens"] == 1 and not src["device_lost"], src
print(fault, "recovered:", {k: src[k] for k in ("frames", "gaps", "xruns", "reopens", "lost_frames")})
PYEOF
done
# the lost run (the last): the journal hears of the loss and of the recovery
grep -qE '^<3>gearwatchd: alsa source lost: .+; reopening$' "$tmp/err" ||
	fail "no log line for the lost device: $(cat "$tmp/err")"
grep -qE '^<5>gearwatchd: alsa source reopened after 1 attempt\(s\), [0-9.]+ s without data$' \
	"$tmp/err" || fail "no log line for the reopen: $(cat "$tmp/err")"
