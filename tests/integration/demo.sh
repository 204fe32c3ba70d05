#!/bin/sh
# The README's main job, tools/demo, end to end: the healthy stretch raises nothing, the
# diagnosis names the spalled planet, and the dashboard the demo's last line offers serves
# that run from its history.
. tests/integration/lib/common.sh

out=$tmp/out
GW_DEMO_DIR="$tmp/demo" GW_BUILD="$build" timeout 300 sh tools/demo >"$out" 2>&1 ||
	fail "tools/demo: $(cat "$out")"
# 48-revolution blocks every 16 (the healthy stretch's third ends at 32.83 s); the spall's
# recording restarts the tracking, its first block (49.38 s) raises danger by itself
grep -q "^alarm\.rig1 #1 t=49\.38s danger (changed) .*{planet spall sev " "$out" ||
	fail "no danger alarm naming the planet spall at 49.38 s (its first block): $(cat "$out")"
grep -q "^features\.rig1 #3 t=32\.83s .* alarm=ok" "$out" ||
	fail "the healthy stretch is not ok: $(cat "$out")"
grep -q "^status\.rig1 .* stopped (final) .* alarm=danger" "$out" ||
	fail "the final status does not carry the danger state: $(cat "$out")"
! grep -q "{sun\|{ring" "$out" || fail "a healthy component was blamed: $(cat "$out")"
grep -q "^   (85 levels messages" "$out" || fail "not 85 levels messages: $(cat "$out")"

# the printed command, on a free port
cmd=$(sed -n 's/^== the dashboard of this run, from its history: //p' "$out")
[ -n "$cmd" ] || fail "no dashboard command: $(cat "$out")"
port=$(free_tcp_port)
$cmd --listen "127.0.0.1:$port" --ready-file "$tmp/web.ready" >"$tmp/web.err" 2>&1 &
pids="$pids $!"
wait_file "$tmp/web.ready" 10
$PY - "$port" <<'PYEOF'
import json, sys, urllib.request
base = "http://127.0.0.1:%s" % sys.argv[1]
st = json.load(urllib.request.urlopen(base + "/api/status", timeout=10))
m = st["machines"][0]
assert m["machine"] == "rig1" and m["state"] == "danger", m
assert [f["component"] for f in m["faults"]] == ["planet"], m["faults"]
# the peak levels of the healthy 33 s and of the spall after it, one point a second: the
# change (each pass of the spall rings the modes; the RMS hardly moves)
tr = json.load(urllib.request.urlopen(base + "/api/trend?machine=rig1&feature=levels.ring_a.peak"
                                      "&from=-10m&to=now&points=600", timeout=10))
pts = tr["points"]
assert len(pts) >= 80, len(pts)
early = [p[2] for p in pts[3:25]]
late = [p[2] for p in pts[-40:]]
assert min(late) > max(early), (max(early), min(late))
page = urllib.request.urlopen(base + "/", timeout=10).read().decode()
assert "<title>" in page, page[:200]
print("demo: danger at 49.38 s naming the planet, its dashboard serves rig1 in danger and "
      "%d points of ring_a.peak, %.1f -> %.1f m/s^2" % (len(pts), max(early), min(late)))
PYEOF
