# SIGHUP with a good config (machine renamed: the topics follow), SIGHUP with a bad config
# (refused with FILE:LINE, the running one stays), SIGTERM mid-stream (exit 0, final status
# published, event log complete). A real-time replay with a subscriber and NOTIFY_SOCKET.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 12 --fault spall
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" analysis block_carrier_revs 2
$PY "$LIB/notify.py" "$tmp/notify.sock" "$tmp/notify" --timeout 30 &
npid=$!
pids="$pids $npid"
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
wait_file "$tmp/notify.sock" 10
gw_daemon_start -l "$tmp/err" NOTIFY_SOCKET="$tmp/notify.sock" "$tmp/g.conf"
sleep 1.5
conf_set "$tmp/g.conf" daemon machine rig2
kill -HUP "$gw_daemon_pid"
sleep 1.5
cp "$tmp/g.conf" "$tmp/good.conf"
printf '[nosuchsection]\n' >>"$tmp/g.conf"
bad_line=$(wc -l <"$tmp/g.conf")
kill -HUP "$gw_daemon_pid"
sleep 1.5
gw_daemon_stop TERM || fail "gearwatchd exit $? after SIGTERM: $(cat "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
wait "$npid"
cat "$tmp/err"
grep -q "reload refused, the running configuration stays: $tmp/g.conf:$bad_line: " "$tmp/err" ||
	fail "bad reload not reported with FILE:LINE"

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
topics = [m["topic"] for m in msgs]
first_rig2 = next(i for i, t in enumerate(topics) if t.endswith(".rig2"))
assert "features.testrig" in topics[:first_rig2], topics[:first_rig2]
assert all(t.endswith(".rig2") for t in topics[first_rig2:]), topics[first_rig2:]
assert topics.count("features.rig2") >= 3, topics        # kept running after the bad reload
final = msgs[-1]
assert final["topic"] == "status.rig2" and final["msg"]["final"], final
st = final["msg"]
assert st["reload"] == {"done": 1, "refused": 1}, st["reload"]
assert 2 * 25600 < st["source"]["frames"] < 12 * 25600, st["source"]   # stopped mid-stream
assert st["alarm_state"] == "danger", st                 # kept across the reload
events = [json.loads(l) for l in open(tmp + "/state/events.jsonl")]
assert events[0]["event"] == "start" and events[-1]["event"] == "stop", events
assert events[-1]["reason"] == "signal" and events[-1]["machine"] == "rig2", events[-1]
assert "dropped_at_stop" in events[-1]["status"]["ring"], events[-1]
notes = [l.split("\t", 1)[1].strip() for l in open(tmp + "/notify")]
assert notes.count("READY=1") == 3 and notes.count("RELOADING=1") == 2, notes
assert notes[-1] == "STOPPING=1", notes
print("reload good/bad, SIGTERM mid-stream: OK")
PYEOF
