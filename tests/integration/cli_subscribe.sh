# gearwatch subscribe: readable lines and --json from a real gearwatchd, sequence gaps
# reported (crafted publisher), and the reconnection when the daemon restarts.
. tests/integration/lib/common.sh

# 1. a publisher that skips sequence numbers 2..4 of features.x
$PY - "$tmp" <<'PYEOF' &
import json, sys, time, zmq
ctx = zmq.Context()
s = ctx.socket(zmq.XPUB)
s.bind("ipc://%s/fake.sock" % sys.argv[1])
s.recv()                                   # the subscription
for seq in (0, 1, 5, 6):
    s.send_multipart([b"features.x", json.dumps({"schema": 1, "seq": seq, "stream_time_s": seq,
                      "rpm": {"mean": 890.0}, "features": {"a.rms": 1.5}}).encode()])
time.sleep(0.5)
PYEOF
pids="$pids $!"
"$GW" subscribe "ipc://$tmp/fake.sock" --count 4 --timeout 10 >"$tmp/fake.out" 2>"$tmp/fake.err" ||
	fail "subscribe to the fake publisher: $(cat "$tmp/fake.err")"
grep -q "features.x: 3 messages lost (seq 2 to 4)" "$tmp/fake.err" || fail "gap: $(cat "$tmp/fake.err")"
[ "$(wc -l <"$tmp/fake.out")" -eq 4 ] || fail "4 lines expected: $(cat "$tmp/fake.out")"
grep -q "^features.x #5 t=5.00s rpm=890.0 .* a.rms=1.5" "$tmp/fake.out" || fail "$(cat "$tmp/fake.out")"

# 2. the real daemon, twice on the same endpoint: one subscriber sees both runs
$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6 --fault spall
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
"$GW" subscribe "ipc://$tmp/pub.sock" --json --timeout 20 >"$tmp/json.out" 2>"$tmp/json.err" &
spid=$!
pids="$pids $spid"
"$GW" subscribe "ipc://$tmp/pub.sock" --topic alarm --timeout 20 >"$tmp/alarm.out" 2>/dev/null &
apid=$!
pids="$pids $apid"
sleep 0.3
for run in 1 2; do
	timeout 30 "$GWD" --config "$tmp/g.conf" 2>"$tmp/d$run.err" || fail "run $run: $(cat "$tmp/d$run.err")"
	sleep 0.3
done
kill -INT "$spid" "$apid"
wait "$spid" || fail "subscribe exit $? after SIGINT"
wait "$apid" || true
grep -q "publisher restarted" "$tmp/json.err" || fail "no restart report: $(cat "$tmp/json.err")"
[ "$(grep -c '"final":true' "$tmp/json.out")" -eq 2 ] || fail "two final status messages expected"
grep -q '"topic":"features.testrig"' "$tmp/json.out" || fail "no features in --json"
grep -q "^alarm.testrig #1 t=.* danger (changed) \[kurtosis: ring_a.kurtosis=" "$tmp/alarm.out" ||
	fail "alarm line: $(cat "$tmp/alarm.out")"
grep -qv "^alarm" "$tmp/alarm.out" && fail "--topic alarm let other topics through"
echo "gearwatch subscribe: OK"
