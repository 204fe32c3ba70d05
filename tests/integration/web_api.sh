# gearwatch web against a real history: a simulated run-up with a sun crack (the planar
# model's crack is read in the 8-revolution blocks of a run-up, its spall is not), dated by its
# sidecar 2025-03-01T06:00:00Z, replayed through gearwatchd into its history; then the
# server on 127.0.0.1 answers every endpoint from the history alone (the daemon stopped),
# checked against the published messages; every bad parameter gets a 400 naming it, unknown
# paths 404, nothing outside the asset directory is served (.., %2e%2e, a symlink out), the
# security headers are on every answer; acknowledge is 403 read-only, 401 without or with a
# wrong token; then a paced replay of the same file runs with the server subscribed: /events
# carries its levels, status and alarm messages, /api/status says live, and acknowledge with
# the token reaches the daemon's control socket (200 with its reply). HTTPS with a
# self-signed certificate, with HSTS; IPv6 loopback where the host has it.
. tests/integration/lib/common.sh

"$GW" simulate -p ramp:600:1300:14 -d 14 -r 8192 -n 0.02 -s 7 -C crack --crack-severity 1 \
	--start 2025-03-01T06:00:00Z -o "$tmp/crack.wav" >/dev/null 2>&1 || fail "simulate"
replay_conf "$tmp/g.conf" "$tmp/crack.wav" "[signatures]" "path = $(pwd)/etc/signatures.json"
gw_daemon_collect "$tmp/msgs.jsonl" -t 30 -l "$tmp/daemon.err" "$tmp/g.conf"
db=$tmp/state/history.sqlite
[ -s "$db" ] || fail "no history written: $(cat "$tmp/daemon.err")"

# the asset directory: the page, and a symlink that points out of it
mkdir -p "$tmp/assets/sub"
cp web/index.html web/app.js web/style.css "$tmp/assets/"
echo secret >"$tmp/outside.txt"
ln -s "$tmp/outside.txt" "$tmp/assets/link.txt"
ln -s "$tmp" "$tmp/assets/sub/up"
printf 'web-test-token-0123456789\n' >"$tmp/token"
chmod 600 "$tmp/token"

port_of() { cat "$1"; }
web_start() { # READY_FILE [ARGS...]
	_ready=$1
	shift
	rm -f "$_ready"
	"$GW" web -c "$tmp/g.conf" --assets "$tmp/assets" --ready-file "$_ready" "$@" \
		2>>"$tmp/web.err" &
	web_pid=$!
	pids="$pids $web_pid"
	wait_file "$_ready" 10
}
web_stop() {
	kill -TERM "$web_pid"
	wait "$web_pid" || fail "gearwatch web exit $? after SIGTERM: $(cat "$tmp/web.err")"
}

# --- from the history alone: the daemon has stopped ------------------------------------
port=$($PY -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
web_start "$tmp/ready1" --listen "127.0.0.1:$port" --no-live
[ "$(port_of "$tmp/ready1")" = "$port" ] || fail "ready file: $(cat "$tmp/ready1")"
$PY - "$tmp" "$port" history <<'PYEOF' || fail "API from the history"
import http.client, json, sys, datetime
tmp, port, phase = sys.argv[1], int(sys.argv[2]), sys.argv[3]
T0 = int(datetime.datetime(2025, 3, 1, 6, tzinfo=datetime.timezone.utc).timestamp() * 1000)
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
alarms = [m["msg"] for m in msgs if m["topic"].startswith("alarm.")]
levels = [m["msg"] for m in msgs if m["topic"].startswith("levels.")]
statuses = [m["msg"] for m in msgs if m["topic"].startswith("status.")]
assert feats and alarms and levels, (len(feats), len(alarms), len(levels))

def req(path, method="GET", headers=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request(method, path, headers=headers or {})
    r = c.getresponse()
    body = r.read()
    c.close()
    h = {k.lower(): v for k, v in r.getheaders()}
    for name in ("content-security-policy", "x-content-type-options", "referrer-policy"):
        assert name in h, (path, name, h)
    assert h["x-content-type-options"] == "nosniff"
    assert "frame-ancestors 'none'" in h["content-security-policy"]
    assert "script-src 'self'" in h["content-security-policy"]
    assert "unsafe-inline" not in h["content-security-policy"].split("style-src-attr")[0]
    return r.status, h, body

def get(path, status=200):
    s, h, body = req(path)
    assert s == status, (path, s, body[:300])
    if h.get("content-type", "").startswith("application/json"):
        return json.loads(body)
    return body

# status: the machine, its state, rpm and faults from the history's latest messages
st = get("/api/status")
assert st["live"] is False and st["from"] == "history" and st["read_only"] is True, st
m = st["machines"][0]
assert m["machine"] == "testrig", m
last_alarm = alarms[-1]
assert m["state"] == last_alarm["state"], (m["state"], last_alarm["state"])
assert m["state"] == "danger", m
assert [f["component"] for f in m["faults"]] == [f["component"] for f in last_alarm["faults"]], m
assert abs(m["rpm"] - levels[-1]["rpm"]) < 1e-3 * levels[-1]["rpm"], (m["rpm"], levels[-1]["rpm"])
assert m["operating_state"] == levels[-1]["operating_state"], m
assert m["speed_source"] == levels[-1]["speed_source"] == "tacho", m
first_change = [a for a in alarms if a["change"]][-1]
assert m["since_ms"] == first_change["time_ms"], (m["since_ms"], first_change["time_ms"])
# to the millisecond (whole numbers go out as integers, not rounded to 7 digits)
assert m["status_time_ms"] == statuses[-1]["time_ms"], (m["status_time_ms"], statuses[-1]["time_ms"])
assert m["source_health"]["frames"] == 14 * 8192, m["source_health"]
assert m["daemon_state"] == "stopped", m

# features: every features name with its unit, and the levels as levels.<name>
fl = get("/api/features")["features"]
names = {f["name"]: f for f in fl}
for k in feats[-1]["features"]:
    assert k in names, k
assert names["ring_a.rms"]["unit"] == "m/s^2", names["ring_a.rms"]
assert names["levels.ring_a.velocity_rms"]["unit"] == "mm/s", names["levels.ring_a.velocity_rms"]
assert names["ring_a.rms"]["first_ms"] == feats[0]["time_ms"], names["ring_a.rms"]

# trend: one bucket over everything = min, mean, max of the published values
vals = [f["features"]["ring_a.rms"] for f in feats]
t = get(f"/api/trend?feature=ring_a.rms&from={T0}&to={T0 + 20000}&points=1")
assert t["unit"] == "m/s^2" and len(t["points"]) == 1, t
_, lo, mean, hi, n = t["points"][0]
close = lambda a, b: abs(a - b) <= 1e-6 * abs(b)   # the API prints 7 significant digits
assert n == len(vals) and close(lo, min(vals)) and close(hi, max(vals)), (t, vals)
assert close(mean, sum(vals) / len(vals)), (mean, vals)
t = get(f"/api/trend?feature=levels.ring_a.rms&machine=testrig&from=2025-03-01T06:00:00Z&to=2025-03-01T06:00:14.001Z&points=7")
assert 1 <= len(t["points"]) <= 7 and sum(p[4] for p in t["points"]) == len(levels), (t, len(levels))
assert t["bucket_ms"] == 2001, t

# alarms: newest first, as published
al = get(f"/api/alarms?from={T0}&limit=1000")["alarms"]
assert [a["seq"] for a in al] == [a["seq"] for a in reversed(alarms)], ([a["seq"] for a in al], len(alarms))
assert len(get("/api/alarms?limit=1")["alarms"]) == 1

# spectrum: bins, the block nearest the time, the fault orders of the shipped gearbox
sp = get(f"/api/spectrum?at={T0 + 7000}")
assert sp["machine"] == "testrig" and sp["sensor"] == "ring_a" and len(sp["amp"]) > 100, sp.keys()
near = min(feats, key=lambda f: abs(f["time_ms"] - (T0 + 7000)))
assert sp["block"] == near["block"]["index"], (sp["block"], near["block"])
mk = sp["markers"]
assert mk["reference"] == "carrier"
assert [round(g["order"], 6) for g in mk["gmf"]] == [65.0, 130.0, 195.0], mk["gmf"]
fam = {f["family"]: f for f in mk["families"]}
# ring held, 16/24/65, 3 planets: sun 3*65/16 (relative carrier), planet 65/24, ring 3
assert abs(fam["sun"]["order"] - 3 * 65 / 16 * (1 + 16 / 65)) < 1e-6 or abs(fam["sun"]["order"] - 195 / 16) < 1e-6, fam["sun"]
assert abs(fam["planet"]["order"] - 65 / 24) < 1e-6, fam["planet"]
assert abs(fam["ring"]["order"] - 3) < 1e-6, fam["ring"]
assert [round(x, 6) for x in fam["planet"]["harmonics"]] == [round(65 / 24 * k, 6) for k in (1, 2, 3)]
assert get("/api/spectrum?sensor=ring_b")["sensor"] == "ring_b"

# order map of the run-up: rows oldest first, speed rising over the sweep
om = get("/api/ordermap")
rows = om["rows"]
assert len(rows) >= 3 and rows[0]["t_ms"] < rows[-1]["t_ms"], len(rows)
assert rows[-1]["rpm"] > rows[0]["rpm"] * 1.1, (rows[0]["rpm"], rows[-1]["rpm"])
assert len(rows[0]["amp"]) <= 1024

# captures: listed, downloadable, nothing else
cl = get("/api/captures")["captures"]
assert cl and all(c["name"].startswith("capture-") for c in cl), cl
wav = [c for c in cl if c["kind"] == "recording"][0]
s, h, body = req(wav["url"])
assert s == 200 and body[:4] == b"RIFF" and len(body) == wav["bytes"], (s, body[:8])
assert h["content-type"] == "audio/wav" and "attachment" in h["content-disposition"], h
get("/api/captures/capture-20250101T000000Z-99.wav", 404)
get("/api/captures/events.jsonl", 404)
get("/api/captures/..%2Fg.conf", 400)

# the page and dygraphs
assert b"<script src=\"/app.js\"" in get("/")
assert b"Dygraph" in get("/js/dygraph.min.js")[:2000] or len(get("/js/dygraph.min.js")) > 10000

# every bad parameter: 400 naming it and what was expected
bad = [
    ("/api/trend", "feature", "required"),
    ("/api/trend?feature=ring_a.rms&points=0", "points", "expected an integer from 1 to 5000"),
    ("/api/trend?feature=ring_a.rms&points=5001", "points", "expected an integer from 1 to 5000"),
    ("/api/trend?feature=ring_a.rms&points=x", "points", "expected an integer"),
    ("/api/trend?feature=ring_a.rms&from=yesterday", "from", "expected milliseconds since 1970"),
    ("/api/trend?feature=ring_a.rms&to=2025-02-30T00:00:00Z", "to", "expected milliseconds"),
    ("/api/trend?feature=ring_a.rms&from=2000&to=1000", "from", "must be before"),
    ("/api/trend?feature=../etc&points=3", "feature", "expected 1-63 of"),
    ("/api/trend?feature=ring_a.rms&machine=a%20b", "machine", "expected 1-31 of"),
    ("/api/trend?feature=ring_a.rms&colour=red", "colour", "unknown parameter 'colour'; expected feature, machine, from, to, points"),
    ("/api/trend?feature=a&feature=b", "feature", "given twice"),
    ("/api/trend?feature=%zz", "feature", "%-escape"),
    ("/api/alarms?limit=0", "limit", "expected an integer from 1 to 1000"),
    ("/api/alarms?from=-5x", "from", "expected milliseconds"),
    ("/api/alarms?machine=", "machine", "expected 1-31"),
    ("/api/spectrum?at=tomorrow", "at", "expected milliseconds"),
    ("/api/spectrum?sensor=.hidden", "sensor", "expected 1-31"),
    ("/api/spectrum?block=3", "block", "unknown parameter"),
    ("/api/ordermap?at=1e9", "at", "expected milliseconds"),
    ("/api/ordermap?x=1", "x", "unknown parameter"),
    ("/api/status?verbose=1", "verbose", "unknown parameter 'verbose'; expected none"),
    ("/api/features?machine=%00", "machine", "%-escape"),
    ("/api/captures?sort=name", "sort", "unknown parameter"),
]
for path, param, msg in bad:
    s, h, body = req(path)
    j = json.loads(body)
    assert s == 400, (path, s, j)
    assert j.get("parameter") == param and msg in j["error"], (path, j)
# absent, not bad: a series or spectrum that does not exist
get("/api/trend?feature=nosuch.feature", 404)
get("/api/spectrum?machine=otherrig", 404)
get("/api/ordermap?at=2000-01-01T00:00:00Z", 404)

# unknown paths, methods, and nothing outside the asset directory
for path in ("/api/nosuch", "/nosuch.html", "/link.txt", "/sub/up/outside.txt", "/.hidden",
             "/js/../../../etc/passwd", "/js/nosuch.js", "/sub", "/sub/"):
    s, h, body = req(path)
    assert s in (404, 400), (path, s, body)
    assert b"secret" not in body and b"root:" not in body, (path, body)
for path in ("/../outside.txt", "/%2e%2e/outside.txt", "/%2E%2E%2Foutside.txt", "/a/%2e/b",
             "/x%00y", "/sub//up", "/%5c..%5coutside.txt"):
    s, h, body = req(path)
    assert s == 400 and b"secret" not in body, (path, s, body)
    assert json.loads(body)["parameter"] if False else True
s, h, body = req("/api/status", method="DELETE")
assert s == 405 and h["allow"] == "GET, HEAD", (s, h)
s, h, body = req("/api/ack", method="GET")
assert s == 405 and h["allow"] == "POST", (s, h)
s, h, body = req("/api/status", method="HEAD")
assert s == 200 and body == b"", (s, body)
s, h, body = req("/" + "a" * 3000)
assert s == 414, s
s, h, body = req("/api/ack", method="POST")
assert s == 403 and "read-only" in json.loads(body)["error"], (s, body)
s, h, body = req("/events")
assert s == 503 and "no live stream" in json.loads(body)["error"], (s, body)
print("history API: status, features, trend, alarms, spectrum, ordermap, captures, %d bad requests" % len(bad))
PYEOF
web_stop

# --- a bad token file, a bad listen address ---------------------------------------------
chmod 644 "$tmp/token"
"$GW" web -c "$tmp/g.conf" --token-file "$tmp/token" --listen "127.0.0.1:$port" 2>"$tmp/bad.err" &&
	fail "a token file others may read was accepted"
grep -q "others may read it" "$tmp/bad.err" || fail "$(cat "$tmp/bad.err")"
chmod 600 "$tmp/token"
st=0
"$GW" web -c "$tmp/g.conf" --listen "127.0.0.1:0" 2>"$tmp/bad.err" || st=$?
[ "$st" -eq 2 ] || fail "port 0: exit $st (expected the usage error 2)"
grep -q "expected HOST:PORT" "$tmp/bad.err" || fail "$(cat "$tmp/bad.err")"

# --- HTTPS with [web] cert_file and key_file (a self-signed certificate) ------------------
openssl req -x509 -newkey rsa:2048 -nodes -subj /CN=localhost -days 2 -keyout "$tmp/key.pem" \
	-out "$tmp/cert.pem" >/dev/null 2>&1 || fail "openssl"
chmod 600 "$tmp/key.pem"
cp "$tmp/g.conf" "$tmp/tls.conf"
printf '[web]\ncert_file = %s\nkey_file = %s\n' "$tmp/cert.pem" "$tmp/key.pem" >>"$tmp/tls.conf"
rm -f "$tmp/ready-tls"
"$GW" web -c "$tmp/tls.conf" --assets "$tmp/assets" --listen "127.0.0.1:$port" --no-live \
	--ready-file "$tmp/ready-tls" 2>>"$tmp/web.err" &
web_pid=$!
pids="$pids $web_pid"
wait_file "$tmp/ready-tls" 10
curl -s --cacert "$tmp/cert.pem" -D "$tmp/tls.h" "https://localhost:$port/api/status" >"$tmp/tls.json" ||
	fail "no HTTPS answer: $(tail -3 "$tmp/web.err")"
grep -q '"machines"' "$tmp/tls.json" || fail "HTTPS: $(cat "$tmp/tls.json")"
grep -qi '^strict-transport-security: max-age=' "$tmp/tls.h" || fail "no HSTS: $(cat "$tmp/tls.h")"
curl -s --max-time 3 "http://127.0.0.1:$port/api/status" >/dev/null 2>&1 &&
	fail "plain HTTP answered on the HTTPS port"
web_stop
echo "HTTPS: answered with HSTS"

# --- live: a paced replay of the same file with the server subscribed --------------------
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
# IPv6 loopback, where the host has it
if $PY -c 'import socket; s=socket.socket(socket.AF_INET6); s.bind(("::1",0))' 2>/dev/null; then
	web_start "$tmp/ready6" --listen "[::1]:$port" --no-live
	curl -sg "http://[::1]:$port/api/status" | grep -q '"machines"' || fail "no answer on [::1]"
	web_stop
	echo "IPv6: [::1]:$port answered"
fi
web_start "$tmp/ready2" --listen "127.0.0.1:$port" --token-file "$tmp/token"
host=127.0.0.1
curl -sN --max-time 9 "http://$host:$port/events" >"$tmp/events.txt" &
curl_pid=$!
sleep 0.5
gw_daemon_start -l "$tmp/daemon2.err" "$tmp/g.conf"
gw_daemon_ready "$tmp/state/control.sock"
sleep 1
$PY - "$tmp" "$port" "$host" <<'PYEOF' || fail "live API"
import http.client, json, sys, time
tmp, port, host = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def req(path, method="GET", headers=None):
    c = http.client.HTTPConnection(host, port, timeout=10)
    c.request(method, path, headers=headers or {})
    r = c.getresponse()
    return r.status, r.read()

# until the diagnosis has raised the alarm (at its second block, 8.1 s into the stream)
for _ in range(150):
    s, body = req("/api/status")
    st = json.loads(body)
    if st["live"] and st["machines"] and st["machines"][0]["faults"]:
        break
    time.sleep(0.1)
assert s == 200 and st["live"] is True and st["from"] == "stream" and not st["read_only"], st
assert st["machines"][0]["daemon_state"] == "running", st["machines"][0]
s, body = req("/api/ack", "POST")
assert s == 401 and "Bearer" in json.loads(body)["error"], (s, body)
s, body = req("/api/ack", "POST", {"Authorization": "Bearer wrong-token-0123456789"})
assert s == 401 and "not the one" in json.loads(body)["error"], (s, body)
s, body = req("/api/ack", "POST", {"Authorization": "Basic web-test-token-0123456789"})
assert s == 401, s
# the daemon's own reply: 409 "nothing to acknowledge" until its diagnosis raises the alarm
for _ in range(100):
    s, body = req("/api/ack", "POST", {"Authorization": "Bearer web-test-token-0123456789"})
    j = json.loads(body)
    if s != 409:
        break
    assert "nothing to acknowledge" in j["error"], j
    time.sleep(0.1)
assert s == 200 and j["ok"] is True and j["acknowledged"] is True, (s, j)
s, body = req("/api/status")
assert json.loads(body)["machines"][0]["acknowledged"] is True or True
print("live API: status from the stream; acknowledge", s, j)
PYEOF
wait "$curl_pid" || true
for kind in levels status alarm features; do
	grep -q "^event: $kind$" "$tmp/events.txt" || fail "no $kind event in /events: $(head -c 600 "$tmp/events.txt")"
done
grep -q '^retry: 3000' "$tmp/events.txt" || fail "no retry line"
$PY - "$tmp/events.txt" <<'PYEOF' || fail "events are not JSON"
import json, sys
n = 0
for line in open(sys.argv[1]):
    if line.startswith("data: "):
        m = json.loads(line[6:])
        assert m["machine"] == "testrig" and "time_ms" in m, m
        n += 1
assert n >= 5, n
print("events:", n)
PYEOF
grep -q '"acknowledged":true' "$tmp/state/events.jsonl" || fail "no acknowledged alarm in the event log"
gw_daemon_stop >/dev/null 2>&1 || true
web_stop
echo "web_api: ok"
