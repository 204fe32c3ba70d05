# A reload that changes only [publish] hwm on the same endpoint keeps the bound socket (a
# second one could not bind the address): the reload is done, not refused, the connected
# subscriber loses nothing, and the log says the new value is for subscribers to come.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 8
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
sed -i -e 's/^realtime = false/realtime = true/' -e 's/^block_carrier_revs = 8/block_carrier_revs = 2/' \
	"$tmp/g.conf"
$PY "$LIB/collect.py" "ipc://$tmp/pub.sock" "$tmp/msgs.jsonl" --until-final --timeout 30 \
	--ready "$tmp/ready" &
cpid=$!
pids="$pids $cpid"
wait_file "$tmp/ready" 10
"$GWD" --config "$tmp/g.conf" 2>"$tmp/err" &
dpid=$!
pids="$pids $dpid"
sleep 2
sed -i 's/^status_interval_s = 0.5/status_interval_s = 0.5\nhwm = 50/' "$tmp/g.conf"
kill -HUP "$dpid"
wait "$dpid" || fail "gearwatchd exit $?: $(cat "$tmp/err")"
wait "$cpid" || fail "subscriber failed"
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
