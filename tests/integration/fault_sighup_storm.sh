# A SIGHUP storm: 300 SIGHUPs in ~1.5 s during a real-time replay, the configuration file
# swapped atomically between a good one (a new alarm threshold each time) and a bad one
# before each. gearwatchd survives, publishes every analysis result (features seq 0..N-1 with
# no gap, as many as it counted), counts each reload it did or refused, and ends in the last
# good configuration. Signals coalesce: the daemon sees fewer than were sent, never more.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6 --fault spall
replay_conf "$tmp/base.conf" "$tmp/rec.wav"
conf_set "$tmp/base.conf" source realtime true
conf_set "$tmp/base.conf" analysis block_carrier_revs 2
cp "$tmp/base.conf" "$tmp/g.conf"
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
dpid=$gw_daemon_pid
gw_daemon_ready "$tmp/state/events.jsonl" 10
sleep 0.5
timeout 20 $PY - "$tmp" "$dpid" <<'PYEOF' || fail "storm: $(cat "$tmp/err" | tail -5)"
import os, signal, sys, time
tmp, pid = sys.argv[1], int(sys.argv[2])
base = open(tmp + "/base.conf").read()
assert "alert = 4\n" in base
sent = 0
for i in range(300):
    last = i == 299
    good = i % 2 == 0 or last
    # a good file: a new alert threshold; a bad one: an unknown section at the end
    text = base.replace("alert = 4\n", "alert = %.3f\n" % (4.5 if last else 4 + i / 1000))
    if not good:
        text += "[nosuchsection]\n"
    with open(tmp + "/g.tmp", "w") as f:
        f.write(text)
    os.replace(tmp + "/g.tmp", tmp + "/g.conf")
    os.kill(pid, signal.SIGHUP)
    sent += 1
    time.sleep(0.003)
open(tmp + "/sent", "w").write("%d\n" % sent)
PYEOF
kill -0 "$dpid" 2>/dev/null || fail "gearwatchd died in the storm: $(tail -5 "$tmp/err")"
gw_daemon_wait || fail "gearwatchd exit $?: $(tail -5 "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
done_log=$(grep -c "reloaded $tmp/g.conf" "$tmp/err" || true)
refused_log=$(grep -c "reload refused, the running configuration stays: $tmp/g.conf:" "$tmp/err" || true)

$PY - "$tmp" "$(cat "$tmp/sent")" "$done_log" "$refused_log" <<'PYEOF'
import json, sys
tmp, sent, done_log, refused_log = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
final = msgs[-1]["msg"]
assert final["final"] and final["state"] == "stopped", final
rl = final["reload"]
assert rl["done"] == done_log and rl["refused"] == refused_log, (rl, done_log, refused_log)
assert rl["done"] >= 1 and rl["refused"] >= 1 and rl["done"] + rl["refused"] <= sent, (rl, sent)
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
seqs = [f["seq"] for f in feats]
assert seqs == list(range(len(seqs))), seqs                   # none lost, none repeated
assert len(feats) == final["processing"]["results"] == final["publish"]["features"], \
    (len(feats), final["processing"], final["publish"])
# 6 s / 0.68 s per result, less the tacho lock: a reload must not restart the analysis
assert len(feats) >= 7, [f["block"]["t_end_s"] for f in feats]
ends = [f["block"]["t_end_s"] for f in feats]
assert all(b > a for a, b in zip(ends, ends[1:])) and ends[-1] > 5, ends
assert final["ring"]["dropped_blocks"] == 0 and final["ring"]["dropped_at_reload"] == 0, final["ring"]
assert final["source"]["frames"] == 6 * 25600, final["source"]   # the whole recording
blocks = [f["block"]["index"] for f in feats]
assert blocks == list(range(blocks[0], blocks[0] + len(blocks))), blocks
alarms = [m["msg"] for m in msgs if m["topic"].startswith("alarm.")]
assert alarms[-1]["rules"][0]["alert"] == 4.5, alarms[-1]["rules"]   # the last good config
print("SIGHUP storm: %d sent, %d reloads done, %d refused, %d features seq 0..%d, no gap"
      % (sent, rl["done"], rl["refused"], len(feats), len(feats) - 1))
PYEOF
