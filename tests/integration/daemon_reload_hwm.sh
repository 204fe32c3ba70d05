# A reload that changes only [publish] hwm on the same endpoint keeps the bound socket (a
# second one could not bind the address): the reload is done, not refused, the connected
# subscriber loses nothing, and the log says the new value is for subscribers to come.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 8
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" analysis block_carrier_revs 2
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
sleep 2
conf_set "$tmp/g.conf" publish hwm 50
kill -HUP "$gw_daemon_pid"
gw_daemon_wait || fail "gearwatchd exit $?: $(cat "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
grep -q "\[publish\] hwm 50 applies to subscribers that connect from now on; connected ones keep 1000" \
	"$tmp/err" || fail "no hwm message: $(cat "$tmp/err")"
$PY - "$tmp" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1] + "/msgs.jsonl")]
final = msgs[-1]["msg"]
assert final["final"] and final["reload"] == {"done": 1, "refused": 0}, final["reload"]
seqs = [m["msg"]["seq"] for m in msgs if m["topic"].startswith("features.")]
assert len(seqs) >= 5 and seqs == list(range(seqs[0], seqs[0] + len(seqs))), seqs
print("hwm reload on the same endpoint: done, %d features messages without a gap" % len(seqs))
PYEOF
