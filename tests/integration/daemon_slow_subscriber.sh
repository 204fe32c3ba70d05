# A subscriber that connects and never reads must not stall processing: with a small
# [publish] hwm the paced replay keeps its pace to the end, and a second subscriber that
# joins later gets the final status. Also a replay of a list of files as one stream.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/a.wav" --seconds 2 --fault spall
$PY "$LIB/gen_recording.py" "$tmp/b.wav" --seconds 2 --fault spall --no-sidecar
replay_conf "$tmp/g.conf" "$tmp/a.wav $tmp/b.wav"
conf_set "$tmp/g.conf" publish status_interval_s 0.1
conf_set "$tmp/g.conf" publish hwm 10
conf_set "$tmp/g.conf" source realtime true
$PY - "ipc://$tmp/pub.sock" "$tmp/stuck" <<'PYEOF' &
import sys, time, zmq
ctx = zmq.Context()
s = ctx.socket(zmq.SUB)
s.setsockopt(zmq.RCVHWM, 1)
s.setsockopt(zmq.RCVBUF, 4096)
s.setsockopt(zmq.SUBSCRIBE, b"")
s.connect(sys.argv[1])
open(sys.argv[2], "w").close()
time.sleep(20)                              # never reads
PYEOF
pids="$pids $!"
wait_file "$tmp/stuck" 10
start=$(date +%s.%N)
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
sleep 0.5
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 15
gw_daemon_wait 20 || fail "gearwatchd exit $?: $(cat "$tmp/err")"
end=$(date +%s.%N)
gw_collect_wait || fail "subscriber failed"
$PY - "$tmp/msgs.jsonl" "$start" "$end" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1])]
final = msgs[-1]["msg"]
took = float(sys.argv[3]) - float(sys.argv[2])
assert final["final"], final
# two 2 s files, one stream: 4 s of frames, no gap, paced: about 4 s, not stalled
assert final["source"]["frames"] == 4 * 25600 and final["source"]["gaps"] == 0, final["source"]
assert 3.9 < took < 12.0, took   # a stall would hit the 20 s timeout
# (the two synthetic files do not join in phase, so the analysis restarts at the border:
# no result is expected from 4 s of such a stream, only that all of it went through)
assert final["processing"]["blocks"] == 51 and final["ring"]["dropped_blocks"] == 0, final
assert final["publish"]["subscriptions"] == 2, final["publish"]
print("stuck subscriber did not stall the paced replay (%.2f s for 4 s); file list: OK" % took)
PYEOF
