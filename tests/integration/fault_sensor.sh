# Sensor faults are not gear faults: a planet-spall simulation written as a 32-bit PCM
# recording (full scale 10 V) is replayed through gearwatchd twice: as it is, the diagnosis
# names the planet spall (the control: it would see the gear fault); with ring_a flat-lined
# (a dead sensor: 0 V) and ring_b clipping (x40, cut at full scale), every alarm record says
# status sensor_fault with both sensors and their kind, and none names a gear fault. 890 rpm
# and the shipped 48-revolution blocks: the planar model's spall is read where its lines fall
# on bins.
. tests/integration/lib/common.sh

"$GW" simulate -p steady:890 -d 25 -r 8192 -n 0.02 -s 7 -C spall --spall-severity 1 \
	-o "$tmp/sim.wav" >/dev/null 2>&1 || fail "simulate"
$PY - "$tmp" <<'PYEOF'
import shutil, sys, warnings
import numpy as np
import scipy.io.wavfile as wavfile
tmp = sys.argv[1]
warnings.simplefilter("ignore")               # the sidecar-free WAV's extra chunks
rate, x = wavfile.read(tmp + "/sim.wav")      # float volts: ring_a, ring_b, tacho
full_scale_v = 10.0
def write(name, y):
    pcm = np.round(np.clip(y / full_scale_v, -1, 1) * 2147483647.0).astype("<i4")
    wavfile.write("%s/%s.wav" % (tmp, name), rate, pcm)
    shutil.copy(tmp + "/sim.json", "%s/%s.json" % (tmp, name))
assert np.abs(x).max() < 0.9 * full_scale_v, np.abs(x).max()
write("good", x)
y = x.copy()
y[:, 0] = 0.0                                 # ring_a: flat line
y[:, 1] *= 40                                 # ring_b: driven into the rails
assert np.mean(np.abs(y[:, 1]) >= full_scale_v) > 0.01
write("faulty", y)
PYEOF

run() { # run NAME: a fast replay of $tmp/NAME.wav, the event log in $tmp/NAME.events
	cat >"$tmp/$1.conf" <<CONF
[daemon]
machine = testrig
[source]
type = replay
path = $tmp/$1.wav
realtime = false
block_frames = 2048
full_scale_v = 10
[analysis]
block_carrier_revs = 48
[publish]
endpoint = ipc://$tmp/pub.sock
wait_for_subscriber = 0
[state]
directory = $tmp/state-$1
[signatures]
path = $(pwd)/etc/signatures.json
[capture]
enabled = false
CONF
	gw_daemon_run "$tmp/$1.conf" || fail "$1: gearwatchd exit $?: $(cat "$tmp/$1.err")"
	cp "$tmp/state-$1/events.jsonl" "$tmp/$1.events"
}
run good
run faulty

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
def alarms(name):
    return [e for e in map(json.loads, open("%s/%s.events" % (tmp, name))) if e["event"] == "alarm"]
good = alarms("good")
assert any({f["component"] for f in a["faults"]} == {"planet"} and a["diagnosis_state"] != "ok"
           for a in good), good                       # the control sees the spall
assert all(a["diagnosis"].get("sensor_faults", []) == [] for a in good), good   # no false clip
bad = alarms("faulty")
assert bad, "no alarm record for the sensor faults"
for a in bad:
    d = a["diagnosis"]
    assert d["status"] == "sensor_fault", d
    kinds = {(s["sensor"], s["kind"]) for s in d["sensor_faults"]}
    assert kinds == {("ring_a", "flat_line"), ("ring_b", "clipping")}, kinds
    assert "ring_a: flat line" in d["reason"] and "ring_b: clipping" in d["reason"], d["reason"]
    assert a["faults"] == [] and a["diagnosis_state"] == "ok", a   # never a gear fault
print("sensor faults: flat_line on ring_a and clipping on ring_b in %d alarm records, no gear "
      "fault; the same data unfaulted names the planet spall" % len(bad))
PYEOF
