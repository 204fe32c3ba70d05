#!/bin/sh
# gearwatch bridge into a real mosquitto broker across an outage: gearwatchd replays 20 s of
# a spalled planet at its real pace; the broker is stopped for 10 s in the middle and started
# again. A subscriber with a persistent session (paho, QoS 1) must receive every levels seq
# the daemon published (a ZeroMQ collector on the daemon's endpoint is the reference) exactly
# once and in order, and every alarm; a subscriber arriving after the replay gets the last
# alarm, retained; the machine's online topic goes true, then false when the bridge stops
# cleanly, as does the bridge's own; the bridge's status counts the reconnection and no drop.
. tests/integration/lib/common.sh
. tests/integration/lib/bridge.sh

secs=20
$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds $secs --fault spall >/dev/null
replay_conf "$tmp/g.conf" "$tmp/r.wav"
conf_set "$tmp/g.conf" source realtime true
port=$(free_tcp_port)
cat >>"$tmp/g.conf" <<EOF
[mqtt]
host = 127.0.0.1
port = $port
site = plant1
client_id = bridge-test
keepalive = 5
[bridge]
state_directory = $tmp/bridge
status_interval_s = 1
EOF
mosq_conf "$tmp/mosq.conf" "$port"
mosq_start "$tmp/mosq.conf" "$port"
$PY "$LIB/mqtt_sub.py" 127.0.0.1 "$port" "$tmp/sub.jsonl" --topic 'gearwatch/#' \
	--client-id persistent-sub --persistent --ready "$tmp/sub.ready" --stop "$tmp/sub.stop" \
	--timeout 60 &
sub_pid=$!
pids="$pids $sub_pid"
wait_file "$tmp/sub.ready" 10

gw_collect_start "$tmp/ref.jsonl" --until-final --timeout $((secs + 30))
bridge_start "$tmp/g.conf"
wait_file "$tmp/bridge/status.json" 10
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
sleep 4
mosq_stop
t_down=$(date +%s.%N)
sleep 10
mosq_start "$tmp/mosq.conf" "$port"
spooled_then=$(bridge_status "$tmp/bridge" mqtt spooled)
gw_daemon_wait $((secs + 30)) || fail "gearwatchd exit $?: $(tail -n 5 "$tmp/d.err")"
gw_collect_wait || fail "the ZeroMQ collector failed"
n_ref=$($PY -c "import json,sys; print(sum(json.loads(l)['topic'] == 'levels.testrig' for l in open(sys.argv[1])))" "$tmp/ref.jsonl")
bridge_wait_drained "$tmp/bridge" mqtt levels "$n_ref" 20
# the late subscriber: nothing but what the broker retained
$PY "$LIB/mqtt_sub.py" 127.0.0.1 "$port" "$tmp/late.jsonl" --topic 'gearwatch/plant1/+/alarm' \
	--timeout 3 --count 1
cp "$tmp/bridge/status.json" "$tmp/status.json"
kill -TERM "$bridge_pid"
wait "$bridge_pid" || fail "the bridge's exit status on SIGTERM: $?"
sleep 0.5
touch "$tmp/sub.stop"
wait "$sub_pid" || fail "the persistent subscriber failed"

$PY - "$tmp/ref.jsonl" "$tmp/sub.jsonl" "$tmp/late.jsonl" "$tmp/status.json" "$spooled_then" \
	"$t_down" "$bridge_log" <<'PYEOF'
import json, sys
ref = [dict(json.loads(l)["msg"], topic=json.loads(l)["topic"]) for l in open(sys.argv[1])]
sub = [json.loads(l) for l in open(sys.argv[2])]
late = [json.loads(l) for l in open(sys.argv[3])]
status = json.load(open(sys.argv[4]))
spooled_then, t_down = int(sys.argv[5] or 0), float(sys.argv[6])
log = open(sys.argv[7]).read()
def want(cond, what):
    assert cond, "%s\nbridge log:\n%s" % (what, log[-3000:])
pre = "gearwatch/plant1/testrig/"
by = {}
for m in sub:
    by.setdefault(m["topic"], []).append(m)
ref_levels = [m["seq"] for m in ref if m["topic"] == "levels.testrig"]
got_levels = [json.loads(m["payload"])["seq"] for m in by.get(pre + "levels", [])]
want(len(ref_levels) >= 15, "the daemon published %d levels messages" % len(ref_levels))
want(got_levels == ref_levels, "levels seq through the outage: got %s, published %s" %
     (got_levels, ref_levels))
# the payload is the daemon's JSON as published
ref_by_seq = {m["seq"]: m for m in ref if m["topic"] == "levels.testrig"}
for m in by[pre + "levels"]:
    p = json.loads(m["payload"])
    want(p == ref_by_seq[p["seq"]], "levels %d: the payload differs from what the daemon sent" % p["seq"])
ref_alarms = [m["seq"] for m in ref if m["topic"] == "alarm.testrig"]
got_alarms = [json.loads(m["payload"])["seq"] for m in by.get(pre + "alarm", [])]
want(len(ref_alarms) >= 2, "the replay raised no alarm: %s" % ref_alarms)
for kind, ref_topic in (("alarm", "alarm.testrig"), ("features", "features.testrig"),
                        ("status", "status.testrig")):
    r = [m["seq"] for m in ref if m["topic"] == ref_topic]
    g = [json.loads(m["payload"])["seq"] for m in by.get(pre + kind, [])]
    # the daemon's first alarm and status go out at its start, which the first of the two
    # subscribers (the collector, the bridge) triggers: the other may miss them; from there
    # on everything, once, in order (levels and features come a second later or more)
    if kind == "features":
        want(g == r, "%s seq: got %s, published %s" % (kind, g, r))
    want(g and g[0] <= (1 if kind == "alarm" else 3) and g == r[r.index(g[0]):], "%s seq: got %s, published %s" % (kind, g, r))
# delivered after the outage: received by the subscriber later than the broker went down
after = [m for m in by[pre + "levels"] if m["t"] > t_down + 9]
want(len(after) >= 8, "only %d levels arrived after the outage" % len(after))
want(spooled_then > 0, "nothing was spooled during the outage (status said %d)" % spooled_then)
# the late subscriber: the last alarm, retained
want(len(late) == 1 and late[0]["retain"], "the late subscriber's alarm: %s" % late)
want(json.loads(late[0]["payload"])["seq"] == ref_alarms[-1], "the retained alarm is not the last")
online = [m["payload"] for m in by.get(pre + "online", [])]
want(online and online[0] == "true" and online[-1] == "false", "machine online: %s" % online)
bonline = [m["payload"] for m in by.get("gearwatch/plant1/bridge/bridge-test/online", [])]
want(bonline and bonline[0] == "true" and bonline[-1] == "false", "bridge online: %s" % bonline)
want(by.get("gearwatch/plant1/bridge/bridge-test/status"), "no bridge status message")
mq = status["mqtt"]
want(mq["reconnects"] >= 1 and mq["connected"], "reconnects in the status: %s" % mq)
want(sum(status["spool"]["dropped"].values()) == 0, "dropped: %s" % status["spool"])
want(mq["delivered"]["levels"] == len(ref_levels), "delivered levels %s" % mq["delivered"])
want("lost the connection to the broker" in log and "delivering the spool" in log, "the log")
print("through a %s-s broker outage: %d levels, %d alarms, %d features in order, %d spooled "
      "at the restart, %d reconnect(s), retained alarm seq %d, online %s" %
      (10, len(got_levels), len(ref_alarms), len(by.get(pre + "features", [])), spooled_then,
       mq["reconnects"], ref_alarms[-1], "->".join(online)))
PYEOF
