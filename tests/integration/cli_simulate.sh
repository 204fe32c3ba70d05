#!/bin/sh
# gearwatch simulate and gearwatch modes end to end: the WAV (channels, rate, float32), the
# sidecar, the TVMS CSV, the modes JSON, and clear errors with a non-zero exit for bad input.
set -eu
gw="${GW_BUILD:-build}/gearwatch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. tests/integration/lib/conf.sh

# expect_error WANT ARGS...: non-zero exit and WANT in stderr
expect_error() {
	want=$1
	shift
	if "$gw" "$@" >"$tmp/out" 2>"$tmp/err"; then
		fail "'$*' succeeded"
	fi
	grep -q -- "$want" "$tmp/err" || fail "'$*': stderr lacks '$want': $(cat "$tmp/err")"
}

"$gw" simulate --profile steady:890 --condition combined --spall-severity 0.5 --rate 8000 \
	--duration 0.5 --noise 0.01 --seed 3 -o "$tmp/rec.wav"
/usr/bin/python3 - "$tmp/rec.wav" "$tmp/rec.json" <<'PY'
import json, struct, sys
data = open(sys.argv[1], "rb").read()
assert data[:4] == b"RIFF" and data[8:12] == b"WAVE"
pos, fmt, frames = 12, None, None
while pos + 8 <= len(data):
    cid, size = data[pos:pos + 4], struct.unpack("<I", data[pos + 4:pos + 8])[0]
    body = data[pos + 8:pos + 8 + size]
    if cid == b"fmt ":
        tag, ch, rate, _, align, bits = struct.unpack("<HHIIHH", body[:16])
        if tag == 0xFFFE:                       # WAVE_FORMAT_EXTENSIBLE: sub-format GUID
            tag = struct.unpack("<H", body[24:26])[0]
        fmt = (tag, ch, rate, bits)
    if cid == b"data":
        frames = size // (4 * fmt[1])
        samples = struct.unpack("<%df" % (size // 4), body)
    pos += 8 + size + (size & 1)
assert fmt == (3, 3, 8000, 32), fmt            # IEEE float, ring_a ring_b tacho, 8 kHz
assert frames == 4000, frames
tacho = samples[2::3]
assert min(tacho) == 0.0 and max(tacho) == 5.0
assert max(abs(v) for v in samples[0::3]) > 1e-3   # the accelerometer carries signal
s = json.load(open(sys.argv[2]))
assert s["rate"] == 8000 and s["condition"] == "combined" and s["profile"] == "steady:890"
ch = s["channels"]
assert [c["name"] for c in ch] == ["ring_a", "ring_b", "tacho"], ch
assert [c["kind"] for c in ch] == ["accel", "accel", "tacho"]
assert ch[0]["sensitivity_mv_per_g"] == 101.3 and ch[1]["sensitivity_mv_per_g"] == 98.68
assert ch[2]["pulses_per_rev"] == 1 and ch[2]["shaft"] == "input"
assert s["spall_severity"] == 0.5 and s["crack_severity"] == 1.0 and s["seed"] == 3
assert s["load_nm"] == 600 and s["duration_s"] == 0.5
PY

# same seed, same bytes (a second apart: no time stamp in the file)
sleep 1
"$gw" simulate --profile steady:890 --condition combined --spall-severity 0.5 --rate 8000 \
	--duration 0.5 --noise 0.01 --seed 3 -o "$tmp/again.wav"
cmp -s "$tmp/rec.wav" "$tmp/again.wav" || fail "same seed gave different recordings"

# a CSV profile, the TVMS export, a config with another channel map
printf 'time_s,rpm\n0,0\n0.2,600\n' > "$tmp/p.csv"
cp etc/gearwatch.conf "$tmp/five.conf"
conf_set "$tmp/five.conf" tacho channel 4
"$gw" simulate --config "$tmp/five.conf" --profile "csv:$tmp/p.csv" --rate 2000 \
	-o "$tmp/csv.wav" --tvms "$tmp/k.csv"
/usr/bin/python3 - "$tmp/csv.json" "$tmp/k.csv" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert [c["kind"] for c in s["channels"]] == ["accel", "accel", "other", "other", "tacho"], s
rows = open(sys.argv[2]).read().splitlines()
head = rows[0].split(",")
assert head[0] == "time_s" and len(head) == 13 and head[1] == "test_sun_p1_n_per_m", head
assert len(rows) == 1 + 400, len(rows)            # 0.2 s (the CSV's length) at 2 kHz
vals = [float(v) for v in rows[1].split(",")[1:]]
assert all(2.8e8 <= v <= 5.6e8 for v in vals), vals  # healthy: between k_min and k_max
PY

# modes: the default model is [model] kind's, planar (36 DOF); --model torsional and
# kind = torsional give the 12-DOF one
"$gw" modes --json > "$tmp/modes.json"
"$gw" modes --model torsional --json > "$tmp/modes-t.json"
printf '[model]\nkind = torsional\n' > "$tmp/tors.conf"
"$gw" modes --config "$tmp/tors.conf" --json > "$tmp/modes-tc.json"
/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
for name, n, kind in (("modes", 36, "planar"), ("modes-t", 12, "torsional"),
                      ("modes-tc", 12, "torsional")):
    m = json.load(open(f"{sys.argv[1]}/{name}.json"))
    hz = m["modes_hz"]
    assert len(hz) == n and hz == sorted(hz) and hz[0] > 10, (name, hz)
    assert m["model"] == kind, (name, m["model"])
    assert m["structure_modes_hz"] == [352, 364, 386, 406, 413]
    assert all(d["share"] >= 0.1 for mode in m["modes"] for d in mode["dominant"])
PY
printf '[model]\nkind = lumped\n' > "$tmp/kind.conf"
expect_error "kind.conf:2: kind: expected one of torsional, planar, got 'lumped'" modes \
	--config "$tmp/kind.conf"
"$gw" modes | grep -q "test.ring" || fail "modes table lacks the bodies"
"$gw" simulate --help | grep -q -- "--spall-severity" || fail "simulate --help"

# errors
expect_error "--profile is required" simulate -o "$tmp/x.wav"
expect_error "expected steady:RPM" simulate --profile sine:3 -o "$tmp/x.wav"
expect_error "expected ramp:RPM0:RPM1:SECONDS" simulate --profile ramp:0:100 -o "$tmp/x.wav"
expect_error "--condition expects healthy" simulate --profile steady:890 --condition broken \
	-o "$tmp/x.wav"
expect_error "--spall-severity needs --condition spall" simulate --profile steady:890 \
	--spall-severity 0.5 -o "$tmp/x.wav"
expect_error "--crack-severity expects a number" simulate --profile steady:890 \
	--condition crack --crack-severity -1 -o "$tmp/x.wav"
expect_error "--rate expects an integer" simulate --profile steady:890 --rate 44100.5 \
	-o "$tmp/x.wav"
expect_error "--duration expects" simulate --profile steady:890 --duration 0 -o "$tmp/x.wav"
expect_error "--seed expects" simulate --profile steady:890 --seed -4 -o "$tmp/x.wav"
expect_error "nothing to write" simulate --profile steady:890
expect_error "unexpected argument" simulate --profile steady:890 -o "$tmp/x.wav" extra
printf 'time_s,rpm\n0,0\n1,abc\n' > "$tmp/bad.csv"
expect_error "bad.csv:3: expected numbers" simulate --profile "csv:$tmp/bad.csv" -o "$tmp/x.wav"
printf '0,0\n2,100\n1,200\n' > "$tmp/order.csv"
expect_error "order.csv:3: time 1 s must be" simulate --profile "csv:$tmp/order.csv" \
	-o "$tmp/x.wav"
expect_error "^gearwatch simulate: $tmp/none.csv: no such file$" simulate --profile "csv:$tmp/none.csv" \
	-o "$tmp/x.wav"
expect_error "cannot create" simulate --profile steady:890 --duration 0.1 \
	-o "$tmp/no/such/dir.wav"
printf '[model]\nk_sp_min_n_per_m = 5e8\nk_sp_max_n_per_m = 4e8\n' > "$tmp/k.conf"
expect_error "k.conf:3: \[model\]: k_sp_max_n_per_m must be" modes --config "$tmp/k.conf"
printf '[structure]\nmode_hz = 300 400\nmode_gain = 1 2 3\n' > "$tmp/s.conf"
expect_error "s.conf:3: \[structure\]: mode_gain has 3 values" modes --config "$tmp/s.conf"
printf '[structure]\nmode_hz = 300 abc\n' > "$tmp/l.conf"
expect_error "l.conf:2: mode_hz: expected numbers" modes --config "$tmp/l.conf"
[ ! -e "$tmp/x.wav" ] || fail "a failed run left x.wav"
echo "cli_simulate: ok"
