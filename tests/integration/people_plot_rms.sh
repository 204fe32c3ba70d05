#!/bin/sh
# gearwatch plot rms on an analytic recording: a mesh-frequency sine whose amplitude grows as
# the square of the speed over a 300 -> 1200 rpm ramp, and a once-per-revolution tacho. Each
# row must span 1/N carrier revolution of the ramp (1.6875 input revolutions for 16/65, N 3),
# its RMS be the sine's amplitude at that speed / sqrt 2, and the fitted slope +40 dB a
# decade; then a steady recording (one speed, slope undefined), and the refusals.
. tests/integration/lib/common.sh

# png_size FILE: "W H" from the IHDR chunk, after checking the PNG signature
png_size() {
	[ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "$1 is not a PNG"
	od -An -tu1 -j16 -N8 "$1" | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }'
}

# gen OUT RPM0 RPM1 SECONDS [notacho]: float32 WAV (volts) and its sidecar
gen() {
	$PY - "$@" <<'PY'
import json, sys
import numpy as np
import scipy.io.wavfile as wavfile
out, rpm0, rpm1, T = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
tacho = len(sys.argv) < 6
rate, sens = 12800, 100.0
t = np.arange(int(T * rate)) / rate
rpm = rpm0 + (rpm1 - rpm0) * t / T
revs = (rpm0 * t + (rpm1 - rpm0) * t * t / (2 * T)) / 60  # input revolutions
amp = 5.0 * (rpm / 1000) ** 2                                # m/s^2 peak, grows as speed^2
acc = amp * np.sin(2 * np.pi * 12.839506 * revs)             # the mesh order of the input
chans = [acc / 9.80665 * sens / 1000]
channels = [{"name": "ring_a", "kind": "accel", "sensitivity_mv_per_g": sens, "angle_deg": 0}]
if tacho:
    chans.append(np.where(revs % 1.0 < 0.25, 5.0, 0.0))
    channels.append({"name": "tacho", "kind": "tacho", "pulses_per_rev": 1, "shaft": "input",
                     "threshold_v": 2.5})
wavfile.write(out, rate, np.stack(chans, axis=1).astype(np.float32))
json.dump({"rate": rate, "condition": "healthy", "channels": channels},
          open(out[:-4] + ".json", "w"))
PY
}

gen "$tmp/ramp.wav" 300 1200 10
"$GW" plot rms "$tmp/ramp.wav" -c etc/gearwatch.conf -o "$tmp/rms.png" -s 640x400 -d "$tmp/rms" ||
	fail "plot rms"
[ "$(png_size "$tmp/rms.png")" = "640 400" ] || fail "rms.png is $(png_size "$tmp/rms.png")"
$PY - "$tmp/rms/rms.dat" "$tmp/rms/speed2.dat" <<'PY'
import math, re, sys
head = open(sys.argv[1]).readline()
rows = [list(map(float, l.split())) for l in open(sys.argv[1]) if not l.startswith("#")]
T, rpm0, rpm1 = 10.0, 300.0, 1200.0
revs = lambda t: (rpm0 * t + (rpm1 - rpm0) * t * t / (2 * T)) / 60
rpm_at = lambda t: rpm0 + (rpm1 - rpm0) * t / T
# the ramp makes 125 input, 24.7 carrier revolutions: 74 thirds, less those before the lock
assert 68 <= len(rows) <= 73, len(rows)
per = 1 / 3 / (16 / 81)  # input revolutions per planet-pass period
for i, (t0, t1, rpm, rms, db) in enumerate(rows):
    assert abs(revs(t1) - revs(t0) - per) < 2e-3 * per, (t0, t1, revs(t1) - revs(t0))
    if i:
        assert t0 == rows[i - 1][1], "windows must abut"
    mean = (revs(t1) - revs(t0)) * 60 / (t1 - t0)
    assert abs(rpm - mean) < 1e-3 * mean, (rpm, mean)
    # RMS of a sine whose amplitude runs along the window: sqrt of the mean of amp^2 / 2
    n = 200
    ms = sum((5.0 * (rpm_at(t0 + (k + 0.5) * (t1 - t0) / n) / 1000) ** 2) ** 2 / 2
             for k in range(n)) / n
    assert abs(rms - math.sqrt(ms)) < 0.01 * math.sqrt(ms), (t0, rms, math.sqrt(ms))
    assert abs(db - 20 * math.log10(rms)) < 2e-3
slope = float(re.search(r"least-squares slope ([-+0-9.]+) dB a decade", head).group(1))
assert abs(slope - 40) < 0.3, slope
# the +40 dB line sits on the data (least squares): mean residual 0
line = [list(map(float, l.split())) for l in open(sys.argv[2]) if not l.startswith("#")]
assert len(line) == 51 and line[-1][0] > line[0][0]
off = sum(db - 40 * math.log10(rpm) for _, _, rpm, _, db in rows) / len(rows)
assert abs(line[0][1] - (off + 40 * math.log10(line[0][0]))) < 1e-2, (line[0], off)
PY
grep -q "set logscale x" "$tmp/rms/plot.gp" || fail "speed axis not logarithmic"

# steady: every period at one speed, its RMS the amplitude / sqrt 2
gen "$tmp/steady.wav" 890 890 6
"$GW" plot rms "$tmp/steady.wav" -c etc/gearwatch.conf -o "$tmp/st.png" -d "$tmp/st" ||
	fail "plot rms steady"
grep -q "no slope (speed range under 10 %)" "$tmp/st/rms.dat" || fail "steady: a slope"
grep -v '^#' "$tmp/st/rms.dat" | awk 'BEGIN { a = 5 * 0.89 * 0.89 / sqrt(2) }
	{ n++; if ($3 < 889 || $3 > 891 || ($4 - a) / a > 0.005 || (a - $4) / a > 0.005) exit 1 }
	END { exit n < 10 }' || fail "steady rows: $(head -3 "$tmp/st/rms.dat")"

# refusals: no tacho, no lock
gen "$tmp/notacho.wav" 890 890 2 notacho
st=0; "$GW" plot rms "$tmp/notacho.wav" -c etc/gearwatch.conf -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 1 ] && grep -q "notacho.wav: rms needs a tacho channel" "$tmp/e" ||
	fail "no tacho: $st $(cat "$tmp/e")"
gen "$tmp/short.wav" 300 300 0.5
st=0; "$GW" plot rms "$tmp/short.wav" -c etc/gearwatch.conf -o "$tmp/x.png" 2>"$tmp/e" || st=$?
[ $st -eq 1 ] && grep -q "short.wav: no whole planet-pass period" "$tmp/e" ||
	fail "no lock: $st $(cat "$tmp/e")"
[ ! -e "$tmp/x.png" ] || fail "a refused plot left a picture"
echo "plot rms: OK"
