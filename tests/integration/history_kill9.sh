# kill -9 of gearwatchd while it writes its history: a real-time replay with a subscriber
# (batch_ms 500), killed three times at different moments and restarted; afterwards the
# database passes PRAGMA integrity_check, and every features message the subscriber received
# more than one batch (and a margin for the queue) before a kill is in it: at most the last
# batch is lost. A last run ends with SIGTERM, which writes its last batch.
. tests/integration/lib/common.sh

"$GW" simulate -p steady:2400 -d 12 -r 8192 -n 0.1 -s 7 -C spall --spall-severity 1 \
	--start 2025-03-01T06:00:00Z -o "$tmp/spall.wav" >/dev/null 2>&1 || fail "simulate"
replay_conf "$tmp/g.conf" "$tmp/spall.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
conf_set "$tmp/g.conf" analysis block_carrier_revs 4
conf_set "$tmp/g.conf" history batch_ms 500
db=$tmp/state/history.sqlite
gw_collect_start "$tmp/msgs.jsonl" --timeout 60

n=1
for delay in 2.3 0.6 3.7; do
	gw_daemon_start -l "$tmp/err$n" "$tmp/g.conf"
	sleep "$delay"
	date +%s%3N >"$tmp/kill$n"
	kill -KILL "$gw_daemon_pid"
	gw_daemon_wait 2>/dev/null || true
	$PY -c "import sqlite3, sys; c = sqlite3.connect('file:' + sys.argv[1] + '?mode=ro', uri=True); r = c.execute('PRAGMA integrity_check').fetchone(); sys.exit(r != ('ok',))" "$db" ||
		fail "integrity_check after kill $n"
	n=$((n + 1))
done
gw_daemon_start -l "$tmp/err$n" "$tmp/g.conf"
sleep 2
gw_daemon_stop TERM || fail "gearwatchd exit $?: $(cat "$tmp/err$n")"
date +%s%3N >"$tmp/kill$n"
sleep 0.3
kill "$gw_collect_pid"
gw_collect_wait 2>/dev/null || true
"$GW" history --db "$db" series >/dev/null || fail "gearwatch history cannot read it"

$PY - "$tmp" <<'PYEOF'
import json, sqlite3, sys
tmp = sys.argv[1]
db = sqlite3.connect("file:%s/state/history.sqlite?mode=ro" % tmp, uri=True)
assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
stored = {t for (t,) in db.execute("SELECT p.t_ms FROM points p JOIN series s ON s.id = p.series"
                                   " WHERE s.name = 'rpm_mean'")}
kills = [int(open("%s/kill%d" % (tmp, i)).read()) for i in (1, 2, 3, 4)]
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
# runs follow one another: a message belongs to the first kill after it was made
lost, safe, late = [], 0, 0
for f in feats:
    k = next(k for k in kills if f["wall_time_ms"] <= k)
    if f["wall_time_ms"] < k - 500 - 400:   # older than a batch and a margin: committed
        safe += 1
        if f["time_ms"] not in stored:
            lost.append((f["seq"], f["wall_time_ms"], k))
    else:
        late += 1
assert safe >= 4, (safe, late)
assert not lost, lost
final = [m["msg"] for m in msgs if m["topic"].startswith("status.") and m["msg"]["final"]]
assert final and final[-1]["history"]["ok"] and final[-1]["history"]["errors"] == 0, final[-1:]
last = [f for f in feats if f["wall_time_ms"] > kills[2]]
assert last and all(f["time_ms"] in stored for f in last), "the SIGTERM run lost its last batch"
print("kill -9: 3 kills, integrity ok after each; %d features messages older than a batch "
      "before a kill all stored (%d younger ones may go); the SIGTERM run stored all %d"
      % (safe, late, len(last)))
PYEOF
