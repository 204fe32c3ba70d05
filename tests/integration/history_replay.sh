# The history of a fast replay: a simulated run-up with a planet spall whose sidecar says it
# began 2025-03-01T06:00:00Z is replayed (realtime = false) with a subscriber; every features
# and alarm message is in the database at its time of measurement (that day: the sidecar's
# start + the stream time, also the messages' time_ms), every block's spectra and the order
# map of the run-up too. `gearwatch history series|trend|alarms|spectrum` print them as
# stored (trend buckets against the published values, computed here). A second replay of
# the same file with [source] start_time dates it that day instead, into the same database.
# Then a SIGHUP keeps the writer for the same path and opens a new file for a new one.
. tests/integration/lib/common.sh

"$GW" simulate -p ramp:600:1300:14 -d 14 -r 8192 -n 0.1 -s 7 -C spall --spall-severity 1 \
	--start 2025-03-01T06:00:00Z -o "$tmp/spall.wav" >/dev/null 2>&1 || fail "simulate"
grep -q '"start_time": "2025-03-01T06:00:00.000Z"' "$tmp/spall.json" || fail "sidecar: $(cat "$tmp/spall.json")"
replay_conf "$tmp/g.conf" "$tmp/spall.wav" "[signatures]" "path = $(pwd)/etc/signatures.json"
db=$tmp/state/history.sqlite
gw_daemon_collect "$tmp/msgs.jsonl" -t 30 -l "$tmp/err" "$tmp/g.conf"
grep -q "history in $db, measurement times sidecar start_time" "$tmp/err" || fail "log: $(cat "$tmp/err")"

H() { "$GW" history --db "$db" "$@"; }
H series >"$tmp/series.txt" || fail "history series"
H series --json >"$tmp/series.jsonl" || fail "history series --json"
H trend ring_a.rms --points 4 >"$tmp/trend.txt" || fail "history trend"
H trend ring_a.rms --points 4 --json >"$tmp/trend.json" || fail "history trend --json"
H trend ring_a.rms --points 4 --csv >"$tmp/trend.csv" || fail "history trend --csv"
H trend rpm_mean --from 2025-03-01T06:00:05Z --to 2025-03-01T06:00:10Z --points 1 --json \
	>"$tmp/rpm.json" || fail "history trend --from --to"
H alarms --json >"$tmp/alarms.jsonl" || fail "history alarms"
H alarms --limit 2 >"$tmp/alarms.txt" || fail "history alarms --limit"
H spectrum --at 2025-03-01T06:00:07Z --json >"$tmp/spectrum.json" || fail "history spectrum"
H spectrum --sensor ring_b --csv >"$tmp/spectrum.csv" || fail "history spectrum --csv"
H trend nosuch.feature 2>"$tmp/nosuch.err" && fail "trend of a missing series succeeded"
grep -q "^gearwatch history: $db: no series 'nosuch.feature'" "$tmp/nosuch.err" || fail "$(cat "$tmp/nosuch.err")"
"$GW" history -c "$tmp/g.conf" series >/dev/null || fail "history with the config's [history] path"

$PY - "$tmp" <<'PYEOF'
import json, sqlite3, sys, datetime
tmp = sys.argv[1]
T0 = int(datetime.datetime(2025, 3, 1, 6, tzinfo=datetime.timezone.utc).timestamp() * 1000)
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
alarms = [m["msg"] for m in msgs if m["topic"].startswith("alarm.")]
final = [m["msg"] for m in msgs if m["topic"].startswith("status.")][-1]
assert len(feats) >= 4 and any(a["change"] for a in alarms), (len(feats), len(alarms))
for f in feats + alarms:   # time of measurement: the sidecar's start + the stream time
    assert f["time_ms"] == T0 + round(f["stream_time_s"] * 1000), (f["time_ms"], f["stream_time_s"])
hist = final["history"]
assert hist["ok"] and hist["errors"] == 0 and hist["dropped"] == 0, hist
assert hist["path"] == tmp + "/state/history.sqlite" and hist["size_bytes"] > 0, hist

db = sqlite3.connect(tmp + "/state/history.sqlite")
assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)
q = lambda sql, *a: db.execute(sql, a).fetchall()
# the database has the values in full, the messages print 10 significant digits
close = lambda a, b: abs(a - b) <= 1e-9 * max(abs(a), abs(b))
rms = q("SELECT p.t_ms, p.value FROM points p JOIN series s ON s.id = p.series"
        " WHERE s.name = 'ring_a.rms' AND s.machine = 'testrig' ORDER BY p.t_ms")
assert [t for t, _ in rms] == [f["time_ms"] for f in feats], (rms, len(feats))
assert all(close(v, f["features"]["ring_a.rms"]) for (_, v), f in zip(rms, feats)), rms
unit = q("SELECT unit, kind FROM series WHERE name = 'ring_a.vel_rms'")
assert unit == [("mm/s", "features")], unit
day = [datetime.datetime.fromtimestamp(t / 1000, datetime.timezone.utc).date() for t, _ in rms]
assert set(day) == {datetime.date(2025, 3, 1)}, day
assert len(q("SELECT * FROM alarms")) == len(alarms)
n_accel = len([k for k in feats[0]["features"] if k.endswith(".vel_rms")])
spectra = q("SELECT sensor, t_ms, block, n, length(amp) FROM spectra ORDER BY t_ms, sensor")
assert len(spectra) == n_accel * len(feats), (len(spectra), n_accel, len(feats))
assert all(s[4] == 4 * s[3] for s in spectra), spectra[:2]
assert {s[1] for s in spectra} == {f["time_ms"] for f in feats}
latest = {k: json.loads(m) for k, m in q("SELECT kind, msg FROM latest WHERE machine = 'testrig'")}
assert latest["features"]["seq"] == feats[-1]["seq"] and latest["alarm"]["seq"] == alarms[-1]["seq"], latest.keys()
assert latest["status"]["final"], latest["status"]
maprows = q("SELECT stretch, min(rpm), max(rpm), count(*) FROM ordermap GROUP BY stretch")
assert len(maprows) == 1 and maprows[0][2] > 1.3 * maprows[0][1], maprows   # one run-up

# the command's outputs against the published values
series = [json.loads(l) for l in open(tmp + "/series.jsonl")]
s = next(x for x in series if x["name"] == "ring_a.rms")
assert s["machine"] == "testrig" and s["unit"] == "m/s^2" and s["count"] == len(feats), s
assert s["first_ms"] == feats[0]["time_ms"] and s["last_ms"] == feats[-1]["time_ms"], s
sp = [x for x in series if x["kind"] == "spectra"]
assert len(sp) == n_accel and all(x["count"] == len(feats) for x in sp), sp
txt = open(tmp + "/series.txt").read()
assert "testrig    features  ring_a.rms" in txt and "2025-03-01T06:00" in txt, txt

trend = json.load(open(tmp + "/trend.json"))
lo, hi = feats[0]["time_ms"], feats[-1]["time_ms"] + 1
width = -(-(hi - lo) // 4)
want = {}
for f in feats:
    want.setdefault((f["time_ms"] - lo) // width, []).append(f["features"]["ring_a.rms"])
assert [p["t_ms"] for p in trend["points"]] == [lo + b * width for b in sorted(want)], trend
for p, b in zip(trend["points"], sorted(want)):
    v = want[b]
    # the trend prints 9 significant digits: up to 5e-9 relative from the value
    close9 = lambda a, b: abs(a - b) <= 5.5e-9 * max(abs(a), abs(b))
    assert p["n"] == len(v) and close9(p["min"], min(v)) and close9(p["max"], max(v)), (p, v)
    assert close9(p["mean"], sum(v) / len(v)), (p, v)
csv = open(tmp + "/trend.csv").read().splitlines()
assert csv[0] == "time,t_ms,min,mean,max,n" and len(csv) == 1 + len(trend["points"]), csv
assert csv[1].startswith("2025-03-01T06:00:"), csv
text = open(tmp + "/trend.txt").read().splitlines()
assert text[0].startswith("# testrig ring_a.rms (features, m/s^2), %d of 4 buckets" % len(want)), text
rpm = json.load(open(tmp + "/rpm.json"))
v = [f["features"]["rpm_mean"] for f in feats if T0 + 5000 <= f["time_ms"] < T0 + 10000]
assert len(rpm["points"]) == 1 and rpm["points"][0]["n"] == len(v) > 0, (rpm, v)
# history trend --json prints 9 significant digits
assert abs(rpm["points"][0]["max"] - max(v)) <= 5e-9 * max(v) and rpm["points"][0]["t_ms"] == T0 + 5000, rpm

got = [json.loads(l) for l in open(tmp + "/alarms.jsonl")]
assert [a["seq"] for a in got] == sorted((a["seq"] for a in alarms), reverse=True), got
assert got[0]["time_ms"] == alarms[-1]["time_ms"], got[0]
two = open(tmp + "/alarms.txt").read().splitlines()
assert len(two) == 2 and two[0].startswith("2025-03-01T06:00:") and "testrig" in two[0], two

spec = json.load(open(tmp + "/spectrum.json"))
near = min(feats, key=lambda f: (abs(f["time_ms"] - (T0 + 7000)), -f["time_ms"]))
assert spec["t_ms"] == near["time_ms"] and spec["block"] == near["block"]["index"], (spec["t_ms"], near["time_ms"])
assert spec["sensor"] == "ring_a" and spec["n"] == len(spec["amp"]) > 100, spec["n"]
assert abs(spec["rpm"] - near["rpm"]["mean"]) < 1e-6 * near["rpm"]["mean"], spec["rpm"]
rows = open(tmp + "/spectrum.csv").read().splitlines()
assert rows[0] == "order,amplitude_m_s2" and rows[1].startswith("0.000000,"), rows[:2]
print("history: %d features, %d alarms, %d spectra, %d map rows of one run-up, all dated "
      "2025-03-01; trend, alarms, spectrum and series as published" %
      (len(feats), len(alarms), len(spectra), maprows[0][3]))
PYEOF

# [source] start_time wins over the sidecar: the same replay dated a day later
conf_set "$tmp/g.conf" source start_time 2025-03-02T12:00:00+01:00
gw_daemon_run -l "$tmp/err2" "$tmp/g.conf" || fail "second replay: $(cat "$tmp/err2")"
grep -q "measurement times from \[source\] start_time" "$tmp/err2" || fail "$(cat "$tmp/err2")"
H trend ring_a.rms --from 2025-03-02T11:00:00Z --points 1000 --json >"$tmp/day2.json" || fail "trend of day 2"
$PY - "$tmp" <<'PYEOF'
import json, sys
t = json.load(open(sys.argv[1] + "/day2.json"))
T1 = 1740913200000   # 2025-03-02T11:00:00Z
# as many blocks as the first replay published (sweep blocks through the run-up)
n = sum(json.loads(l)["topic"] == "features.testrig" for l in open(sys.argv[1] + "/msgs.jsonl"))
assert n >= 4 and sum(p["n"] for p in t["points"]) == n, (n, t["points"])
assert all(T1 + 3000 <= p["t_ms"] < T1 + 15000 for p in t["points"]), t["points"][:2]
PYEOF

# day 2 replayed once more: every point a repeat, counted once; the rollup rows (written from
# the writer's memory at its commits) are the raw rows grouped by minute and by hour
gw_daemon_run -l "$tmp/err3" "$tmp/g.conf" || fail "third replay: $(cat "$tmp/err3")"
$PY - "$db" <<'PYEOF'
import sqlite3, sys
c = sqlite3.connect("file:" + sys.argv[1] + "?mode=ro", uri=True)
for table, step in (("minute", 60000), ("hour", 3600000)):
    raw = {(s, t): (lo, hi, sm, n) for s, t, lo, hi, sm, n in c.execute(
        "SELECT series, t_ms - t_ms % ?1, min(value), max(value), sum(value), count(*) FROM points"
        " GROUP BY 1, 2", (step,))}
    rolled = {(s, t): (lo, hi, sm, n) for s, t, lo, hi, sm, n in c.execute(
        "SELECT series, t_ms, vmin, vmax, vsum, n FROM " + table)}
    assert raw.keys() == rolled.keys(), (table, sorted(raw.keys() ^ rolled.keys())[:5])
    for k, (lo, hi, sm, n) in raw.items():
        r = rolled[k]
        assert (lo, hi, n) == (r[0], r[1], r[3]), (table, k, raw[k], r)
        assert abs(sm - r[2]) <= 1e-12 * n * max(1.0, abs(sm)), (table, k, raw[k], r)
for s, n_raw, n in c.execute("SELECT id, n_raw, (SELECT count(*) FROM points WHERE series = id)"
                             " FROM series"):
    assert n_raw == n, ("n_raw", s, n_raw, n)
print("rollups = raw rows grouped:", c.execute("SELECT count(*) FROM minute").fetchone()[0],
      "minute rows")
PYEOF

# SIGHUP: the same path keeps the writer; a new path opens a new database
replay_conf "$tmp/r.conf" "$tmp/spall.wav"
conf_set "$tmp/r.conf" source realtime true
conf_set "$tmp/r.conf" publish wait_for_subscriber 0
conf_set "$tmp/r.conf" history path "$tmp/one.sqlite"
conf_set "$tmp/r.conf" history batch_ms 100
gw_daemon_start -l "$tmp/err3" "$tmp/r.conf"
sleep 2
conf_set "$tmp/r.conf" history raw_days 1
kill -HUP "$gw_daemon_pid"
sleep 1.5
conf_set "$tmp/r.conf" history path "$tmp/two.sqlite"
kill -HUP "$gw_daemon_pid"
sleep 1.5
gw_daemon_stop TERM || fail "gearwatchd exit $?: $(cat "$tmp/err3")"
[ "$(grep -c "history: writing $tmp/one.sqlite" "$tmp/err3")" = 1 ] || fail "one.sqlite reopened: $(cat "$tmp/err3")"
grep -q "history: writing $tmp/two.sqlite" "$tmp/err3" || fail "two.sqlite not opened: $(cat "$tmp/err3")"
$PY - "$tmp" <<'PYEOF'
import sqlite3, sys
tmp = sys.argv[1]
n = []
for name in ("one", "two"):
    db = sqlite3.connect("file:%s/%s.sqlite?mode=ro" % (tmp, name), uri=True)
    assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    n.append(db.execute("SELECT count(*) FROM latest WHERE kind = 'status'").fetchone()[0])
    st = db.execute("SELECT msg FROM latest WHERE kind = 'status'").fetchone()
assert n == [1, 1], n
assert '"final":true' in st[0], st[0][:200]       # the stop flushed its last batch
print("reload: kept one.sqlite for the same path, opened two.sqlite for a new one")
PYEOF
