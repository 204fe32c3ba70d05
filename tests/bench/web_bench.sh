#!/bin/sh
# gearwatch web: how fast it answers. A 2-minute replay of the rig (4 channels at 25.6 kHz, a
# spalled planet) goes into a history; gearwatch web serves it on loopback. For each API
# endpoint the page uses, the median and the slowest of 20 answers; then the page itself in
# headless Chromium (tests/integration/lib/cdp.py): from the navigation to the page saying it
# has drawn everything (body data-ready), median of 5 loads. Figures only, never a pass/fail
# on timing.
set -eu
build=${GW_BUILD:-build}
case $build in /*) ;; *) build=$(pwd)/$build ;; esac
tmp=$(mktemp -d /tmp/gw-web-bench.XXXXXX)
pids=""
trap 'for p in $pids; do kill $p 2>/dev/null || true; done; rm -rf "$tmp"' EXIT
PY=/usr/bin/python3
LIB=$(pwd)/tests/integration/lib
$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 120 --rate 25600 --accels 3 \
	--channels 4 --fault spall >/dev/null
cat >"$tmp/g.conf" <<EOF
[daemon]
machine = rig1
[source]
type = replay
path = $tmp/rec.wav
realtime = false
[signatures]
path = $(pwd)/etc/signatures.json
[state]
directory = $tmp/state
[publish]
endpoint = ipc://$tmp/pub.sock
EOF
"$build/gearwatchd" --config "$tmp/g.conf" 2>"$tmp/d.err" || { cat "$tmp/d.err"; exit 1; }
port=$($PY -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$build/gearwatch" web --config "$tmp/g.conf" --listen "127.0.0.1:$port" --no-live \
	--ready-file "$tmp/ready" 2>"$tmp/web.err" &
pids="$pids $!"
i=0
while [ ! -e "$tmp/ready" ]; do
	i=$((i + 1))
	[ $i -lt 200 ] || { cat "$tmp/web.err"; exit 1; }
	sleep 0.05
done
cd "$LIB"
$PY - "$port" "$tmp" "$(stat -c %s "$tmp/state/history.sqlite")" <<'PYEOF'
import json, statistics, sys, time, urllib.request
from cdp import Browser, find_binary
port, tmp, db_bytes = sys.argv[1], sys.argv[2], int(sys.argv[3])
base = "http://127.0.0.1:%s" % port
print("gearwatch web: a 120 s replay's history (%.1f MB), served on loopback, 2 cores" % (db_bytes / 1e6))
paths = ["/api/status", "/api/features", "/api/alarms",
         "/api/trend?feature=levels.ring_a.rms&from=-1h&to=now&points=500",
         "/api/trend?feature=ring_a.kurtosis&from=-1h&to=now&points=500",
         "/api/spectrum", "/api/captures", "/"]  # (a steady run: no sweep for /api/ordermap)
for p in paths:
    ms, size = [], 0
    for _ in range(20):
        t0 = time.perf_counter()
        size = len(urllib.request.urlopen(base + p, timeout=10).read())
        ms.append((time.perf_counter() - t0) * 1e3)
    print("  %-66s median %5.1f ms, max %5.1f ms, %6d bytes" % (p, statistics.median(ms), max(ms), size))
if not find_binary():
    print("  (no chromium: the page load is not measured)")
    sys.exit(0)
with Browser(tmp) as b:
    loads = []
    for _ in range(5):
        t0 = time.perf_counter()
        b.open(base + "/", width=1400, height=1800)
        while not b.eval("document.readyState === 'complete' && document.body.dataset.ready === 'yes'"):
            if time.perf_counter() - t0 > 30:
                raise SystemExit("the page did not get ready within 30 s")
            time.sleep(0.01)
        loads.append((time.perf_counter() - t0) * 1e3)
    print("  the page in headless Chromium, navigation to everything drawn: median %.0f ms, "
          "max %.0f ms (5 loads)" % (statistics.median(loads), max(loads)))
PYEOF
