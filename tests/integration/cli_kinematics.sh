#!/bin/sh
# gearwatch kinematics end to end: the table, the JSON keys and values, help and usage errors.
set -eu
gw="${GW_BUILD:-build}/gearwatch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$gw" kinematics --rpm 890 > "$tmp/table"
for want in "gear mesh *190.4527 Hz" "carrier *2.9300 Hz" "sun local fault *35.7099 Hz" \
	"planet local fault *7.9355 Hz" "ring local fault *8.7901 Hz"; do
	grep -q "$want" "$tmp/table" || fail "table lacks '$want'"
done

"$gw" kinematics --rpm 890 --json > "$tmp/k.json"
/usr/bin/python3 - "$tmp/k.json" <<'PY'
import json, sys
k = json.load(open(sys.argv[1]))
def near(a, b, rel=1e-6):
    assert abs(a - b) <= rel * abs(b), (a, b)
near(k["input_hz"], 890 / 60)
near(k["carrier_hz"], 890 / 60 * 16 / 81)
near(k["mesh_hz"], 190.4526749)
near(k["sun_fault_hz"], 35.70987654)
near(k["planet_fault_hz"], 7.935528121)
near(k["ring_fault_hz"], 8.790123457)
near(k["planet_pass_hz"], 8.790123457)
oc, oi = k["orders_carrier"], k["orders_input"]
for key in ("mesh", "sun_fault", "planet_fault", "ring_fault", "planet_pass"):
    assert key in oc and key in oi, key
near(oc["mesh"], 65); near(oc["sun_fault"], 12.1875); near(oc["planet_fault"], 65 / 24)
near(oc["ring_fault"], 3); near(oc["planet_pass"], 3)
near(oi["mesh"], 65 * 16 / 81)
PY

# a config of another gearbox through --config
cat > "$tmp/g.conf" <<'CONF'
[gearbox]
sun_teeth = 20
planet_teeth = 30
ring_teeth = 80
planets = 4
module_mm = 3
pressure_angle_deg = 20
CONF
"$gw" kinematics --config "$tmp/g.conf" --rpm 1200 --json > "$tmp/g.json"
/usr/bin/python3 -c "
import json,sys; k=json.load(open('$tmp/g.json'))
assert abs(k['mesh_hz']-320)<1e-9 and abs(k['sun_fault_hz']-64)<1e-9, k"

# help and usage errors
"$gw" --help | grep -q kinematics || fail "gearwatch --help does not list kinematics"
"$gw" kinematics --help | grep -q -- "--rpm" || fail "kinematics --help lacks --rpm"
if "$gw" frobnicate 2>"$tmp/err"; then fail "unknown command accepted"; fi
grep -q "unknown command 'frobnicate'; valid commands: kinematics" "$tmp/err" || fail "bad message: $(cat "$tmp/err")"
if "$gw" kinematics --rpm 890 --bogus 2>"$tmp/err"; then fail "unknown option accepted"; fi
grep -q "usage: gearwatch kinematics" "$tmp/err" || fail "no usage on unknown option"
if "$gw" kinematics 2>"$tmp/err"; then fail "missing --rpm accepted"; fi
grep -q -- "--rpm is required" "$tmp/err" || fail "no message for missing --rpm"
if "$gw" kinematics --rpm fast 2>"$tmp/err"; then fail "--rpm fast accepted"; fi
grep -q "expects a speed in rpm" "$tmp/err" || fail "no message for bad --rpm"
printf '[gearbox]\nplanets = 4\n' > "$tmp/bad.conf"
if "$gw" kinematics --config "$tmp/bad.conf" --rpm 890 2>"$tmp/err"; then fail "bad config accepted"; fi
grep -q "^$tmp/bad.conf:2: \[gearbox\]: 4 planets cannot be equally spaced" "$tmp/err" || fail "bad config message: $(cat "$tmp/err")"
if "$gw" kinematics --config "$tmp/none.conf" --rpm 890 2>"$tmp/err"; then fail "missing config accepted"; fi
grep -q "none.conf: cannot open" "$tmp/err" || fail "missing config message"
echo ok
