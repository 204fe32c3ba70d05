# Bad recordings through the real binaries: gearwatch analyze and gearwatchd's replay source.
# Empty, cut in the header, cut in the data, missing, a directory, random bytes, 1000 and 0
# channels, rate 0, a sidecar that disagrees with the file, a channel map beyond the file,
# NaN and infinite samples. Refused files: exit 1 naming the file, never a signal or a hang.
# A cut recording is analysed as far as it goes; non-finite samples are replaced, counted and
# reported (gearwatchd: final status source.bad_samples), never printed as features.
. tests/integration/lib/common.sh

# Known bugs in code this test does not own (reported): listed as XFAIL, and an XPASS fails so
# that the entry is removed once fixed.
# (none at the moment: analyze-nan and analyze-side4 were fixed in tools/cmd_analyze.c)
known_bugs=" "
xfail=""
check() { # check LABEL MESSAGE: a case failed; a known bug is listed and not counted
	case $known_bugs in *" $1 "*) case $xfail in *" $1"*) ;; *) xfail="$xfail $1" ;; esac; return 0 ;; esac
	fail "$@"
}

$PY "$LIB/gen_recording.py" "$tmp/good.wav" --seconds 3.5

# files made from the good one (headers: a canonical 44-byte header written by Python)
$PY - "$tmp" <<'PYEOF'
import os, shutil, struct, sys
tmp = sys.argv[1]
good = open(f"{tmp}/good.wav", "rb").read()
data = good.index(b"data") + 8

def put(name, b, sidecar=True):
    open(f"{tmp}/{name}.wav", "wb").write(b)
    if sidecar:
        shutil.copy(f"{tmp}/good.json", f"{tmp}/{name}.json")

def header(channels, rate, bits=16, tag=1, data_size=64):
    block = channels * bits // 8
    return (b"RIFF" + struct.pack("<I", 36 + data_size) + b"WAVEfmt " +
            struct.pack("<IHHIIHH", 16, tag, channels, rate, rate * block, block, bits) +
            b"data" + struct.pack("<I", data_size))

put("empty", b"")
put("head", good[:30])
frame = 3 * 4
cut = data + frame * int(25600 * 3.0) + 5          # 3 s and a partial frame
put("cut", good[:cut])
put("random", bytes((i * 7919 + 13) % 251 for i in range(4096)))
put("ch1000", header(1000, 25600, data_size=2000 * 8) + bytes(2000 * 8), sidecar=False)
put("ch0", header(0, 25600) + bytes(64), sidecar=False)
put("rate0", header(3, 0) + bytes(64), sidecar=False)
nan = bytearray(good)
for k in (0, 1000, 5000, 30001, 60002):
    nan[data + 4 * k:data + 4 * k + 4] = struct.pack("<f", float("nan") if k % 2 == 0 else float("inf"))
put("nan", bytes(nan))
# a sidecar of 4 channels (an extra one at the end) beside the 3-channel file
j = open(f"{tmp}/good.json").read()
put("side4", good)
k = j.rindex("]")
open(f"{tmp}/side4.json", "w").write(j[:k] + ', {"name": "x", "kind": "other"}' + j[k:])
# no sidecar: the config maps a sensor to channel 7 of a 3-channel file
put("nomap", good, sidecar=False)
PYEOF
mkdir "$tmp/dir.wav"

setconf() { # setconf OUT SECTION.KEY=VALUE...: the shipped config with these values
	out=$1
	shift
	cp etc/gearwatch.conf "$out"
	for kv; do
		sec=${kv%%.*}
		rest=${kv#*.}
		conf_set "$out" "$sec" "${rest%%=*}" "${rest#*=}"
	done
}
daemon_conf() { # daemon_conf RECORDING [extra lines]
	setconf "$tmp/d.conf" daemon.machine=testrig source.path="$1" source.realtime=false \
		source.block_frames=2048 analysis.block_carrier_revs=8 \
		publish.endpoint="ipc://$tmp/pub.sock" state.directory="$tmp/state"
	shift
	for l in "$@"; do echo "$l" >>"$tmp/d.conf"; done
}

refused() { # refused NAME WHAT [config lines]: both binaries exit 1 naming the file (or the
	   # config line at fault) and saying WHAT
	name=$1
	what=$2
	shift 2
	f="$tmp/$name.wav"
	setconf "$tmp/r.conf" analysis.block_carrier_revs=8
	for l in "$@"; do echo "$l" >>"$tmp/r.conf"; done
	rc=0
	timeout 30 "$GW" analyze "$f" --config "$tmp/r.conf" >"$tmp/out" 2>"$tmp/err" || rc=$?
	[ "$rc" -eq 1 ] || check "analyze-$name" "analyze $name: exit $rc, $(cat "$tmp/err")"
	{ grep -q "$f\|\.conf:[0-9]" "$tmp/err" && grep -q "$what" "$tmp/err"; } || check "analyze-$name" "analyze $name: message '$(cat "$tmp/err")' lacks '$what'"
	daemon_conf "$f" "$@"
	rc=0
	gw_daemon_run -t 30 -l "$tmp/err" "$tmp/d.conf" >"$tmp/out" || rc=$?
	[ "$rc" -eq 1 ] || check "daemon-$name" "gearwatchd $name: exit $rc, $(cat "$tmp/err")"
	{ grep -q "$f\|\.conf:[0-9]" "$tmp/err" && grep -q "$what" "$tmp/err"; } || check "daemon-$name" "gearwatchd $name: message '$(cat "$tmp/err")' lacks '$what'"
	cases=$((cases + 2))
}
setconf "$tmp/a.conf" analysis.block_carrier_revs=8
"$GW" analyze "$tmp/good.wav" --config "$tmp/a.conf" --json >"$tmp/good.json.out" || fail "good recording refused"
cases=0
refused empty ": ."
refused head ": ."
refused missing ": ."
refused dir ": ."
refused random ": ."
refused ch1000 ": ."
refused ch0 ": ."
refused rate0 ": ."
refused side4 "channel"
refused nomap "channel" "[sensor.far]" "channel = 7" "sensitivity_mv_per_g = 100"

# cut in the data: analysed as far as it goes; gearwatchd delivers every whole frame
"$GW" analyze "$tmp/cut.wav" --config "$tmp/a.conf" --json >"$tmp/cut.out" 2>"$tmp/err" || fail "cut: analyze: $(cat "$tmp/err")"
run_daemon() { # run_daemon RECORDING: run to the end with a subscriber, final status in $tmp/final
	daemon_conf "$1"
	conf_set "$tmp/d.conf" publish wait_for_subscriber 10
	rm -f "$tmp/msgs"
	gw_daemon_collect "$tmp/msgs" -l "$tmp/err" "$tmp/d.conf"
	tail -n 1 "$tmp/msgs" >"$tmp/final"
	rm -rf "$tmp/state"
}
run_daemon "$tmp/cut.wav"
$PY - "$tmp/final" <<'PYEOF' || fail "cut: final status"
import json, sys
m = json.loads(open(sys.argv[1]).read())["msg"]
assert m["final"] and m["source"]["frames"] == 25600 * 3, m["source"]
assert m["source"]["bad_samples"] == 0, m["source"]
PYEOF

# NaN and infinite samples
run_daemon "$tmp/nan.wav"
$PY - "$tmp/final" <<'PYEOF' || fail "nan: gearwatchd final status"
import json, sys
m = json.loads(open(sys.argv[1]).read())["msg"]
assert m["final"] and m["source"]["bad_samples"] == 5, m["source"]
PYEOF
"$GW" analyze "$tmp/nan.wav" --config "$tmp/a.conf" >"$tmp/nan.txt" 2>&1 || fail "nan: analyze exit $?"
# the file is called nan.wav: look for NaN values everywhere but in the line naming it
! grep -v '^file: ' "$tmp/nan.txt" | grep -qiw "nan" ||
	check analyze-nan "analyze prints NaN features: $(grep -v '^file: ' "$tmp/nan.txt" | grep -iw -m 2 'nan' | tr -s ' ')"
grep -q "^bad samples: 5 non-finite samples replaced by 0" "$tmp/nan.txt" ||
	check analyze-nan "analyze does not report the 5 non-finite samples: $(head -3 "$tmp/nan.txt")"
"$GW" analyze "$tmp/nan.wav" --config "$tmp/a.conf" --json >"$tmp/nan.out" 2>&1 || fail "nan: analyze --json exit $?"
$PY - "$tmp/good.json.out" "$tmp/nan.out" <<'PYEOF' || check analyze-nan "analyze --json leaves out the features NaN samples spoilt"
import json, sys
good, bad = (json.load(open(p)) for p in sys.argv[1:3])
missing = sorted(set(good["features"]) - set(bad["features"]))
assert not missing, missing
PYEOF
cases=$((cases + 5))
for x in $xfail; do echo "XFAIL (known bug): $x"; done
for x in $known_bugs; do
	case "$xfail " in *" $x "*) ;; *) fail "$x: XPASS, remove it from known_bugs" ;; esac
done
echo "$cases bad recordings tried"
