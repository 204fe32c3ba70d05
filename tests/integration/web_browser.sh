# The dashboard in a real browser (Debian's chromium-headless-shell over the DevTools
# protocol, lib/cdp.py): a healthy run-up dated 2025-03-01T06:00:00Z followed by a steady run
# with a planet spall is replayed through gearwatchd into its history; the page served from
# it must show the machine in danger with its fault, trends with data (the chart canvases
# have drawn pixels, the points are in the DOM), the spectrum with its fault-family legend,
# the order map of the run-up, the alarm list and the captures. Acknowledge: a server without
# a token file disables the button; with one, a wrong token is refused (401) and the right
# one reaches a running gearwatchd (a paced replay), which acknowledges. Screenshots go to
# $GW_WEB_SCREENSHOTS when set (docs/img/ is made so: see docs/dashboard.md).
. tests/integration/lib/common.sh

command -v chromium-headless-shell >/dev/null || command -v chromium >/dev/null ||
	fail "no chromium-headless-shell (tools/debian-packages.txt)"
"$GW" simulate -p ramp:300:900:12 -d 12 -r 8192 -n 0.02 -s 3 --start 2025-03-01T06:00:00Z \
	-o "$tmp/runup.wav" >/dev/null 2>&1 || fail "simulate run-up"
# the shipped 48-revolution blocks at 890 rpm, where the planar model's spall is read (its
# lines fall between the bins of shorter blocks)
"$GW" simulate -p steady:890 -d 30 -r 8192 -n 0.02 -s 4 -C spall --spall-severity 1.5 \
	--start 2025-03-01T06:00:12Z -o "$tmp/spall.wav" >/dev/null 2>&1 || fail "simulate spall"
replay_conf "$tmp/g.conf" "$tmp/runup.wav $tmp/spall.wav" "[signatures]" "path = $(pwd)/etc/signatures.json"
conf_set "$tmp/g.conf" daemon machine rig1
conf_set "$tmp/g.conf" analysis block_carrier_revs 48
gw_daemon_collect "$tmp/msgs.jsonl" -t 60 -l "$tmp/daemon.err" "$tmp/g.conf"
[ -s "$tmp/state/history.sqlite" ] || fail "no history: $(cat "$tmp/daemon.err")"
printf 'browser-test-token-0123456789\n' >"$tmp/token"
chmod 600 "$tmp/token"

free_port() { $PY -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
web_start() { # READY PORT [ARGS...]
	_r=$1
	_p=$2
	shift 2
	rm -f "$_r"
	"$GW" web -c "$tmp/g.conf" --listen "127.0.0.1:$_p" --ready-file "$_r" "$@" 2>>"$tmp/web.err" &
	web_pid=$!
	pids="$pids $web_pid"
	wait_file "$_r" 10
}
ro_port=$(free_port)
web_start "$tmp/ready-ro" "$ro_port" --no-live
ro_pid=$web_pid
port=$(free_port)
web_start "$tmp/ready" "$port" --token-file "$tmp/token"

gw_shots=${GW_WEB_SCREENSHOTS:-$tmp/shots}
mkdir -p "$gw_shots"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" source path "$tmp/spall.wav"
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
PYTHONPATH=$LIB timeout 120 $PY - "$tmp" "$port" "$ro_port" "$gw_shots" "$GWD" <<'PYEOF' || fail "browser: $(tail -5 "$tmp/web.err")"
import json, os, re, subprocess, sys, time
from cdp import Browser
tmp, port, ro_port, shots, gwd = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5]

NONBLANK = """(sel) => { const cs = [...document.querySelectorAll(sel)];
  let n = 0; for (const c of cs) { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && (d[i] < 235 || d[i + 1] < 235 || d[i + 2] < 235)) n++; }
  return [cs.length, n]; }"""

def nonblank(b, sel):
    return b.eval(f"({NONBLANK})({json.dumps(sel)})")

with Browser(tmp) as b:
    b.open(f"http://127.0.0.1:{port}/", width=1400, height=1900)
    assert b.wait("document.body.dataset.ready === 'yes'", 30), b.console
    assert b.wait("document.querySelectorAll('#trend-charts canvas').length > 0", 10)
    time.sleep(0.5)
    errors = [c for c in b.console if "exception" in c or "Content Security Policy" in c]
    assert not errors, errors
    # the machine's state, in colour, with its fault
    card = b.eval("""(() => { const c = document.querySelector('.machine[data-machine="rig1"]');
      return c && { state: c.querySelector('.state').textContent,
        colour: getComputedStyle(c.querySelector('.state')).backgroundColor,
        rpm: c.querySelector('[data-key="rpm"]').textContent,
        op: c.querySelector('[data-key="operating_state"]').textContent,
        src: c.querySelector('[data-key="speed_source"]').textContent,
        sev: [...c.querySelectorAll('table.faults tbody tr td:nth-child(3)')].map(td => td.textContent),
        faults: [...c.querySelectorAll('table.faults tbody tr td:first-child')].map(td => td.textContent),
        frames: c.querySelector('[data-key="frames"]').textContent }; })()""")
    assert card and card["state"] == "danger", card
    assert card["colour"] == "rgb(198, 40, 40)", card
    assert "rpm" in card["rpm"] and float(card["rpm"].split()[0]) > 800, card
    assert card["faults"] and card["faults"][0].startswith("planet"), card
    assert card["src"] == "tacho", card
    # severity with its interval: "0.985 [0.95–1.02]"
    assert re.fullmatch(r"[0-9.]+ \[[0-9.]+–([0-9.]+|…)\]", card["sev"][0]), card
    assert card["frames"] == str(42 * 8192), card
    # trends: points in the DOM, drawn lines on the canvases
    trends = b.eval("[...document.querySelectorAll('#trend-charts .trend')].map(t => [t.dataset.feature, Number(t.dataset.points)])")
    assert trends and all(n > 5 for _, n in trends), trends
    charts, px = nonblank(b, "#trend-charts canvas")
    assert px > 2000, (charts, px)
    # the spectrum and its fault families
    bins = b.eval("Number(document.getElementById('spectrum-chart').dataset.bins)")
    assert bins > 100, bins
    _, spx = nonblank(b, "#spectrum-chart canvas")
    assert spx > 2000, spx
    legend = b.eval("document.getElementById('spectrum-legend').textContent")
    for fam in ("mesh harmonics", "sun", "planet", "ring"):
        assert fam in legend, legend
    # the order map of the run-up
    rows = b.eval("Number(document.getElementById('ordermap-canvas').dataset.rows)")
    assert rows >= 3, rows
    _, mpx = nonblank(b, "#ordermap-canvas")
    assert mpx > 100000, mpx
    info = b.eval("document.getElementById('ordermap-info').textContent")
    assert "rpm" in info, info
    alarms = b.eval("document.querySelectorAll('#alarm-table tbody tr.danger').length")
    assert alarms >= 1, alarms
    caps = b.eval("[...document.querySelectorAll('#capture-table a')].map(a => a.getAttribute('href'))")
    assert caps and all(c.startswith("/api/captures/capture-") for c in caps), caps
    b.screenshot(os.path.join(shots, "dashboard.png"))
    print(f"page: state {card['state']}, {len(trends)} trends ({px} px), spectrum {bins} bins ({spx} px), "
          f"order map {rows} rows, {alarms} alarms, {len(caps)} captures")

    # acknowledge: a wrong token is refused
    b.eval("document.getElementById('ack').click()")
    assert b.wait("!document.getElementById('ack-form').hidden", 5)
    b.eval("document.getElementById('ack-token').value = 'not-the-token-000000000'")
    b.eval("document.getElementById('ack-form').requestSubmit()")
    assert b.wait("document.getElementById('ack-result').dataset.status === '401'", 10), \
        b.eval("document.getElementById('ack-result').textContent")
    # the right one reaches the daemon: a paced replay, until its diagnosis raises the alarm
    d = subprocess.Popen([gwd, "--config", tmp + "/g.conf"], stderr=open(tmp + "/daemon2.err", "w"))
    try:
        ok = False
        for _ in range(120):   # the first 48-revolution block ends 16.4 s into the stream
            b.eval("document.getElementById('ack-result').dataset.status = ''")
            b.eval("document.getElementById('ack').click()")
            b.eval("document.getElementById('ack-token').value = 'browser-test-token-0123456789'")
            b.eval("document.getElementById('ack-form').requestSubmit()")
            b.wait("document.getElementById('ack-result').dataset.status", 5)
            st = b.eval("document.getElementById('ack-result').dataset.status")
            if st == "200":
                ok = True
                break
            assert st in ("409", "503"), (st, b.eval("document.getElementById('ack-result').textContent"))
            time.sleep(0.25)
        text = b.eval("document.getElementById('ack-result').textContent")
        assert ok and text.startswith("acknowledged"), text
        assert b.wait("document.getElementById('link').classList.contains('live')", 10)
        b.eval("window.scrollTo(0, 0)")
        time.sleep(0.3)
        b.screenshot(os.path.join(shots, "dashboard-live.png"), full_page=False)
        print("acknowledge:", text)
    finally:
        d.terminate()
        d.wait(20)

    # without a token file the page is read-only
    b.open(f"http://127.0.0.1:{ro_port}/", width=1400, height=1000)
    assert b.wait("document.body.dataset.ready === 'yes'", 30)
    assert b.eval("document.getElementById('ack').disabled") is True
    assert "read-only" in b.eval("document.getElementById('ack').title")
    print("read-only page: acknowledge disabled")
PYEOF
grep -q '"acknowledged":true' "$tmp/state/events.jsonl" || fail "the daemon logged no acknowledge"
echo "web_browser: ok (screenshots in $gw_shots)"
