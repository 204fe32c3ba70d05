# gearwatch subscribe: sequence gaps (a crafted publisher), --topic and --json, then readable
# lines from a real gearwatchd and the reconnection when the daemon restarts.
. tests/integration/lib/common.sh

# 1. a publisher that skips sequence numbers 2..4 of features.x and also sends alarm.x
$PY - "$tmp" <<'PYEOF' &
import json, sys, time, zmq
ctx = zmq.Context()
s = ctx.socket(zmq.XPUB)
s.bind("ipc://%s/fake.sock" % sys.argv[1])
s.recv()                                   # the subscription
for seq in (0, 1, 5, 6):
    s.send_multipart([b"alarm.x", json.dumps({"schema": 1, "seq": seq, "state": "ok"}).encode()])
    s.send_multipart([b"features.x", json.dumps({"schema": 1, "seq": seq, "stream_time_s": seq,
                      "rpm": {"mean": 890.0}, "features": {"a.rms": 1.5}}).encode()])
time.sleep(0.5)
PYEOF
pids="$pids $!"
"$GW" subscribe "ipc://$tmp/fake.sock" --topic features --count 4 --timeout 10 >"$tmp/fake.out" \
	2>"$tmp/fake.err" || fail "subscribe to the fake publisher: $(cat "$tmp/fake.err")"
grep -q "features.x: 3 messages lost (seq 2 to 4)" "$tmp/fake.err" || fail "gap: $(cat "$tmp/fake.err")"
[ "$(wc -l <"$tmp/fake.out")" -eq 4 ] || fail "4 lines expected: $(cat "$tmp/fake.out")"
grep -q "^features.x #5 t=5.00s rpm=890.0 .* a.rms=1.5" "$tmp/fake.out" || fail "$(cat "$tmp/fake.out")"
grep -q "^alarm" "$tmp/fake.out" && fail "--topic features let alarm.x through"
$PY - "$tmp" <<'PYEOF' &
import json, sys, time, zmq
ctx = zmq.Context()
s = ctx.socket(zmq.XPUB)
s.bind("ipc://%s/fake2.sock" % sys.argv[1])
s.recv()
s.send_multipart([b"status.x", b'{"schema":1,"seq":0,"final":true}'])
time.sleep(0.5)
PYEOF
pids="$pids $!"
"$GW" subscribe "ipc://$tmp/fake2.sock" --json --until-final --timeout 10 >"$tmp/json.out" ||
	fail "--json --until-final"
[ "$(cat "$tmp/json.out")" = '{"schema":1,"seq":0,"final":true}' ] || fail "--json: $(cat "$tmp/json.out")"
# a speed from the vibration is said on the levels line; from the tacho it goes unsaid
$PY - "$tmp" <<'PYEOF' &
import json, sys, time, zmq
ctx = zmq.Context()
s = ctx.socket(zmq.XPUB)
s.bind("ipc://%s/fake3.sock" % sys.argv[1])
s.recv()
for seq, src in ((0, "tacho"), (1, "vibration")):
    s.send_multipart([b"levels.x", json.dumps({"schema": 1, "seq": seq, "stream_time_s": seq,
                      "rpm": 890.0, "operating_state": "steady", "alarm_state": "ok",
                      "speed_source": src, "levels": {}}).encode()])
time.sleep(0.5)
PYEOF
pids="$pids $!"
"$GW" subscribe "ipc://$tmp/fake3.sock" --count 2 --timeout 10 >"$tmp/src.out" ||
	fail "subscribe levels"
grep -q "^levels.x #0 t=0.00s rpm=890.0 steady alarm=ok$" "$tmp/src.out" &&
	grep -q "^levels.x #1 t=1.00s rpm=890.0 steady alarm=ok speed=vibration$" "$tmp/src.out" ||
	fail "speed source on the levels line: $(cat "$tmp/src.out")"

# 2. the real daemon, twice on the same endpoint: one subscriber (the only one, so that
# wait_for_subscriber waits for it each time) sees both runs and reports the restart
$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6 --fault spall
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
"$GW" subscribe "ipc://$tmp/pub.sock" --timeout 60 >"$tmp/sub.out" 2>"$tmp/sub.err" &
spid=$!
pids="$pids $spid"
for run in 1 2; do
	gw_daemon_run -t 30 -l "$tmp/d$run.err" "$tmp/g.conf" || fail "run $run: $(cat "$tmp/d$run.err")"
	# the final status reached the subscriber before the next run starts
	i=0
	while [ "$(grep -c '(final)' "$tmp/sub.out")" -lt "$run" ]; do
		i=$((i + 1))
		[ "$i" -gt 200 ] && fail "run $run: no final status: $(cat "$tmp/sub.out")"
		sleep 0.05
	done
done
kill -INT "$spid"
wait "$spid" || fail "subscribe exit $? after SIGINT"
grep -q "publisher restarted" "$tmp/sub.err" || fail "no restart report: $(cat "$tmp/sub.err")"
grep -q "^alarm.testrig #1 t=.* danger (changed) \[kurtosis: ring_a.kurtosis=" "$tmp/sub.out" ||
	fail "alarm line: $(cat "$tmp/sub.out")"
grep -q "^features.testrig #1 t=5.53s.* rpm=890.0 alarm=danger .* ring_a.crest=" "$tmp/sub.out" ||
	fail "features line: $(cat "$tmp/sub.out")"
# levels every second, the speed from the first one, the state once three seconds are in
grep -q "^levels.testrig #0 t=1.00s rpm=89[0-9].[0-9] unknown alarm=[a-z]* ring_a.rms=[0-9.]* ring_a.peak=" \
	"$tmp/sub.out" || fail "levels line: $(cat "$tmp/sub.out")"
grep -q "^levels.testrig #5 t=6.00s rpm=89[0-9].[0-9] steady .* ring_b.velocity_rms=" "$tmp/sub.out" ||
	fail "levels line 5: $(cat "$tmp/sub.out")"
grep -q "^status.testrig #[0-9]* t=6.00s stopped (final) rpm=89[0-9].[0-9] steady" "$tmp/sub.out" ||
	fail "final status line: $(cat "$tmp/sub.out")"
echo "gearwatch subscribe: OK"
