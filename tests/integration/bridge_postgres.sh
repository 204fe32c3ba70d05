#!/bin/sh
# gearwatch bridge into a real PostgreSQL 15 server (initdb into $tmp, run as the user
# postgres, its socket in its own directory): --init-db makes the tables; a paced replay of
# 15 s goes in while the server is stopped for 4 s and started again; every levels, features
# and alarm message the daemon published must be there exactly once (rows counted per seq),
# one level-values row per sensor and levels message, the typed columns equal to the JSON's.
# Then the bridge is made to send everything again (its cursor set back to 0): a redelivery
# must not add a row (ON CONFLICT DO NOTHING on the key).
. tests/integration/lib/common.sh
. tests/integration/lib/bridge.sh

secs=15
pg_port=$(free_tcp_port)
pg_start "$tmp/pg" "$pg_port"
$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds $secs --fault spall >/dev/null
replay_conf "$tmp/g.conf" "$tmp/r.wav"
conf_set "$tmp/g.conf" source realtime true
cat >>"$tmp/g.conf" <<EOF
[postgres]
conninfo = $pg_conninfo
batch_rows = 50
[mqtt]
site = plant1
[bridge]
state_directory = $tmp/bridge
EOF
"$GW" bridge --config "$tmp/g.conf" --init-db >"$tmp/init.out" 2>&1 || fail "--init-db: $(cat "$tmp/init.out")"
grep -q "gearwatch_levels, gearwatch_level_values, gearwatch_features, gearwatch_alarms ready" "$tmp/init.out" ||
	fail "--init-db said: $(cat "$tmp/init.out")"
# again: nothing to do, no error
"$GW" bridge --config "$tmp/g.conf" --init-db >/dev/null 2>&1 || fail "a second --init-db failed"

gw_collect_start "$tmp/ref.jsonl" --until-final --timeout $((secs + 30))
bridge_start "$tmp/g.conf"
wait_file "$tmp/bridge/status.json" 10
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
sleep 4
pg_stop "$tmp/pg"
sleep 4
spooled_then=$(bridge_status "$tmp/bridge" postgres spooled)
pg_start "$tmp/pg" "$pg_port"
gw_daemon_wait $((secs + 30)) || fail "gearwatchd exit $?: $(tail -n 5 "$tmp/d.err")"
gw_collect_wait || fail "the ZeroMQ collector failed"
n_ref=$($PY -c "import json,sys; print(sum(json.loads(l)['topic'] == 'levels.testrig' for l in open(sys.argv[1])))" "$tmp/ref.jsonl")
bridge_wait_drained "$tmp/bridge" postgres levels "$n_ref" 20
cp "$tmp/bridge/status.json" "$tmp/status.json"
kill -TERM "$bridge_pid"
wait "$bridge_pid" || fail "the bridge's exit status on SIGTERM: $?"

dump() {
	psql_q "SELECT 'levels', seq, count(*), max(rpm), max(operating_state), max(message->>'seq') FROM gearwatch_levels GROUP BY seq
		UNION ALL SELECT 'features', seq, count(*), max(rpm), max(alarm_state), max(message->>'seq') FROM gearwatch_features GROUP BY seq
		UNION ALL SELECT 'alarm', seq, count(*), NULL, max(state), max(message->>'seq') FROM gearwatch_alarms GROUP BY seq
		UNION ALL SELECT 'values', seq, count(*), max(rms), string_agg(sensor, ',' ORDER BY sensor), NULL FROM gearwatch_level_values GROUP BY seq
		ORDER BY 1, 2" >"$1"
}
dump "$tmp/rows1"
# the example Grafana dashboard's queries run against these tables (Grafana's macros
# replaced the way it does: the time filter, the machine variable as a quoted list)
$PY - docs/grafana/gearwatch-fleet.json >"$tmp/grafana.sql" <<'PYEOF'
import json, sys
d = json.load(open(sys.argv[1]))
for p in d["panels"]:
    for t in p["targets"]:
        sql = t["rawSql"].replace("$__timeFilter(time)", "time > now() - interval '1 day'")
        print(sql.replace("$machine", "'testrig'").replace("\n", " ") + ";")
PYEOF
while IFS= read -r q; do
	out=$(psql_q "$q" 2>&1) || fail "a query of docs/grafana/gearwatch-fleet.json failed: $q: $out"
	[ -n "$out" ] || fail "a query of docs/grafana/gearwatch-fleet.json found nothing: $q"
done <"$tmp/grafana.sql"
# a redelivery of everything: the cursor back to 0, the bridge started again
echo 0 >"$tmp/bridge/cursor-postgres"
rm "$tmp/bridge/status.json"
bridge_start "$tmp/g.conf"
i=0
wait_file "$tmp/bridge/status.json" 10
until [ "$(bridge_status "$tmp/bridge" postgres spooled)" = 0 ] &&
	[ "$(bridge_status "$tmp/bridge" postgres connected)" = true ]; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "the redelivery did not finish: $(tail -n 5 "$bridge_log")"
	sleep 0.1
done
cp "$tmp/bridge/status.json" "$tmp/status2.json"
kill -TERM "$bridge_pid"
wait "$bridge_pid" || fail "the second bridge's exit status: $?"
dump "$tmp/rows2"

$PY - "$tmp/ref.jsonl" "$tmp/rows1" "$tmp/rows2" "$tmp/status.json" "$tmp/status2.json" \
	"$spooled_then" "$bridge_log" <<'PYEOF'
import json, sys
ref = [dict(json.loads(l)["msg"], topic=json.loads(l)["topic"]) for l in open(sys.argv[1])]
rows1 = [l.rstrip("\n").split("|") for l in open(sys.argv[2])]
rows2 = open(sys.argv[3]).read()
status, status2 = json.load(open(sys.argv[4])), json.load(open(sys.argv[5]))
spooled_then = int(sys.argv[6] or 0)
log = open(sys.argv[7]).read()
def want(cond, what):
    assert cond, "%s\nbridge log:\n%s" % (what, log[-3000:])
got = {}
for kind, seq, n, num, text, mseq in rows1:
    got.setdefault(kind, {})[int(seq)] = (int(n), num, text, mseq)
for kind in ("levels", "features", "alarm"):
    r = {m["seq"]: m for m in ref if m["topic"] == kind + ".testrig"}
    g = got.get(kind, {})
    want(r, "the daemon published no %s" % kind)
    # alarm seq 0 goes out at the daemon's start, which the collector's subscription may
    # trigger before the bridge's arrives
    missing = sorted(set(r) - set(g) - ({0} if kind == "alarm" else set()))
    want(not missing, "%s: seq %s not in the database" % (kind, missing))
    want(all(v[0] == 1 for v in g.values()), "%s: duplicated rows %s" % (kind, g))
    want(set(g) <= set(r), "%s: rows of seq never published" % kind)
    for s, (n, num, text, mseq) in g.items():
        want(int(mseq) == s, "%s %d: the jsonb message's seq is %s" % (kind, s, mseq))
        m = r[s]
        if kind == "levels":
            want((m["rpm"] is None and num == "") or abs(float(num) - m["rpm"]) < 1e-9,
                 "levels %d rpm %s, the message says %s" % (s, num, m["rpm"]))
            want(text == m["operating_state"], "levels %d operating_state" % s)
        if kind == "alarm":
            want(text == m["state"], "alarm %d state" % s)
levels = {m["seq"]: m for m in ref if m["topic"] == "levels.testrig"}
sensors = sorted({k.rsplit(".", 1)[0] for m in levels.values() for k in m["levels"]})
for s, (n, rms, names, _) in got["values"].items():
    want(names == ",".join(sensors), "level values of %d: sensors %s, expected %s" % (s, names, sensors))
    want(abs(float(rms) - max(levels[s]["levels"][x + ".rms"] for x in sensors)) < 1e-9,
         "level values %d: rms" % s)
want(set(got["values"]) == set(got["levels"]), "a levels row without its values or the reverse")
pg = status["postgres"]
want(spooled_then > 0, "nothing spooled while the server was down (%d)" % spooled_then)
want(pg["reconnects"] >= 1 and pg["failures"] >= 1, "the status: %s" % pg)
want(sum(status["spool"]["dropped"].values()) == 0, "dropped: %s" % status["spool"])
want(open(sys.argv[2]).read() == rows2, "the redelivery changed the rows")
delivered2 = sum(status2["postgres"]["delivered"].values())
want(delivered2 >= len(got["levels"]) and status2["postgres"]["rows"] == 0,
     "the redelivery: %s" % status2["postgres"])
print("PostgreSQL restarted during the replay: %d levels, %d features, %d alarms, %d level "
      "values, each once; %d spooled meanwhile; a redelivery of %d messages added no row" %
      (len(got["levels"]), len(got["features"]), len(got["alarm"]), sum(v[0] for v in got["values"].values()),
       spooled_then, delivered2))
PYEOF
