# A reload while gearwatchd waits for its first subscriber ([publish] wait_for_subscriber)
# leaves the start of the acquisition to the main loop: one acquisition thread, not a second
# one started by the reload beside it, both writing the one ring (blocks doubled, lost or torn).
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6
replay_conf "$tmp/w.conf" "$tmp/rec.wav"
conf_set "$tmp/w.conf" source realtime true
gw_daemon_start -l "$tmp/err" "$tmp/w.conf"
# the daemon waits (wait_for_subscriber = 10) once its event log has the start record
wait_file "$tmp/state/events.jsonl" 10
wait_grep 10 "$tmp/state/events.jsonl" "start record" '"start"'
kill -HUP "$gw_daemon_pid"
wait_grep 10 "$tmp/err" "reload while waiting" "reloaded"
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
# the replay runs in real time: the acquisition threads can be counted while it runs
wait_grep 10 "$tmp/msgs.jsonl" "features message" '"features\.'
n=$(cat /proc/"$gw_daemon_pid"/task/*/comm | grep -c '^gw-acquire' || true)
[ "$n" = 1 ] || fail "$n acquisition threads after a reload while waiting (one expected)"
gw_daemon_wait 30 || fail "gearwatchd exit $?: $(cat "$tmp/err")"
gw_collect_wait || fail "the subscriber failed"
$PY - "$tmp" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1] + "/msgs.jsonl")]
final = msgs[-1]["msg"]
assert final["final"] and final["reload"] == {"done": 1, "refused": 0}, final["reload"]
assert final["source"]["frames"] == 6 * 25600 and final["source"]["gaps"] == 0, final["source"]
assert final["ring"]["dropped_blocks"] == 0, final["ring"]
levels = [m["msg"]["stream_time_s"] for m in msgs if m["topic"].startswith("levels.")]
assert levels == [float(k) for k in range(1, 7)], levels
print("reload while waiting for a subscriber: one acquisition, %d frames" % final["source"]["frames"])
PYEOF
