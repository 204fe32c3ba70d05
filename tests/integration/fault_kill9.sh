# kill -9 then restart: a real-time replay of a sun crack (diagnosis danger at ~5.5 s of
# stream, with etc/signatures.json: the evidence of the first two 2.7 s blocks; the planar
# model's crack is read in 8-revolution blocks, its spall only in longer ones), acknowledged
# through `gearwatch ctl ack`, killed with
# SIGKILL five times at different moments (right after the ack was confirmed, during the
# start, before, at and after the alarm) and restarted each time; then a torn last line (a
# crash mid-write) is left in the log before a last start that ends with SIGTERM.
# Afterwards every line of the event log is complete JSON, every alarm change a subscriber
# received and the confirmed ack are in it, the torn line was cut (reported), and a
# restart does not re-raise the acknowledged alarm: it comes up acknowledged. Last, a healthy
# run (the gear repaired while stopped) lets the restored ack lapse after 3 ok blocks,
# and the run after it restores nothing.
. tests/integration/lib/common.sh

"$GW" simulate -p steady:890 -d 20 -r 8192 -n 0.02 -s 7 -C crack --crack-severity 1 \
	-o "$tmp/crack.wav" >/dev/null 2>&1 || fail "simulate"
replay_conf "$tmp/g.conf" "$tmp/crack.wav" "[signatures]" "path = $(pwd)/etc/signatures.json"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
gw_collect_start "$tmp/msgs.jsonl" --timeout 60

start() { # start N: gearwatchd in the background, stderr in $tmp/errN
	gw_daemon_start -l "$tmp/err$1" "$tmp/g.conf"
}
kill9() {
	kill -KILL "$gw_daemon_pid"
	gw_daemon_wait 2>/dev/null || true
}
ack_when_up() { # poll `ctl ack` until the alarm is up and the ack confirmed
	i=0
	until timeout 5 "$GW" ctl -c "$tmp/g.conf" ack >"$tmp/ack$1" 2>&1; do
		i=$((i + 1))
		[ $i -gt 200 ] && fail "no alarm to acknowledge after 20 s: $(cat "$tmp/ack$1")"
		sleep 0.1
	done
}

# 1: acknowledged, then killed at once: the confirmed ack must be on disk
start 1
ack_when_up 1
kill9
# 2-5: killed during the start, and before, around and after the alarm (~5.5 s of stream)
n=2
for delay in 0.05 4 5.8 7.5; do
	start $n
	sleep "$delay"
	kill9
	n=$((n + 1))
done
# 6: a crash mid-write left a torn line; the restart cuts it and goes on
printf '{"event":"alarm","stream_time_s":3.1,"sta' >>"$tmp/state/events.jsonl"
start 6
gw_daemon_ready "$tmp/state/control.sock" 10
i=0
until timeout 5 "$GW" ctl -c "$tmp/g.conf" status >"$tmp/st6" 2>&1 && grep -q '"state":"danger"' "$tmp/st6"; do
	i=$((i + 1))
	[ $i -gt 200 ] && fail "no alarm after a restart: $(cat "$tmp/st6")"
	sleep 0.1
done
sleep 0.6 # a status message after the alarm
gw_daemon_stop TERM || fail "gearwatchd exit $? after SIGTERM: $(cat "$tmp/err6")"
sleep 0.3
kill "$gw_collect_pid"
gw_collect_wait 2>/dev/null || true
grep -q "events.jsonl ended in a torn line (a crash while writing it): cut 41 bytes" "$tmp/err6" ||
	fail "torn line not reported: $(cat "$tmp/err6")"
grep -q "acknowledged before the restart (event log), still acknowledged" "$tmp/err6" ||
	fail "ack not restored: $(cat "$tmp/err6")"
grep -q '"acknowledged":true' "$tmp/st6" || fail "status after restart: $(cat "$tmp/st6")"

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
raw = open(tmp + "/state/events.jsonl").read()
assert raw.endswith("\n"), raw[-200:]
events = [json.loads(l) for l in raw.splitlines()]          # every line complete JSON
starts = [i for i, e in enumerate(events) if e["event"] == "start"]
# the kill at 0.05 s may come before run 2 wrote its start record (or in the middle of it:
# then run 3 cut it)
assert len(starts) in (5, 6), [e["event"] for e in events]
assert [e["event"] for e in events].count("stop") == 1 and events[-1]["event"] == "stop", events[-1]
segs = [events[a:b] for a, b in zip(starts, starts[1:] + [len(events)])]

def key(m):
    return (m["seq"], m["stream_time_s"], m["state"], m["previous"], m["acknowledged"])

logged = {key(e) for e in events if e["event"] == "alarm"}
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
changes = [m["msg"] for m in msgs if m["topic"].startswith("alarm.") and m["msg"]["change"]]
assert changes, "the subscriber saw no alarm change"
missing = [key(m) for m in changes if key(m) not in logged]
assert not missing, missing                                    # published => logged

ack = json.load(open(tmp + "/ack1"))
assert ack["ok"] and ack["acknowledged"] and ack["logged"], ack
acked = [e for e in segs[0] if e["event"] == "alarm" and e["acknowledged"]]
assert acked and acked[-1]["diagnosis_state"] == ack["state"], (ack, segs[0])

# every later raise of the diagnosis to the acknowledged level comes up acknowledged
raised = 0
for s in segs[1:]:
    ups = [e for e in s if e["event"] == "alarm" and e["diagnosis_state"] != "ok"]
    for e in ups:
        assert e["acknowledged"], e
        assert {f["component"] for f in e["faults"]} == {"sun"}, e["faults"]
    raised += bool(ups)
assert raised >= 2, raised                                     # runs 4, 5 and 6 reach it

assert segs[-1][0].get("repaired_bytes") == 41, segs[-1][0]
final = events[-1]["status"]
assert final["eventlog"]["repaired_bytes"] == 41 and final["eventlog"]["lost_events"] == 0, final["eventlog"]
assert final["eventlog"]["ok"], final["eventlog"]
print("kill -9: %d cycles, %d log lines all complete JSON, %d alarm changes received and "
      "logged, ack confirmed and restored in %d later runs, torn line of 41 bytes cut"
      % (5, len(events), len(changes), raised))
PYEOF

# 7: repaired while stopped: a healthy run lets the restored ack lapse, on the record
"$GW" simulate -p steady:890 -d 14 -r 8192 -n 0.02 -s 8 -C healthy -o "$tmp/healthy.wav" \
	>/dev/null 2>&1 || fail "simulate healthy"
cp "$tmp/g.conf" "$tmp/h.conf"
conf_set "$tmp/h.conf" source path "$tmp/healthy.wav"
conf_set "$tmp/h.conf" source realtime false
gw_daemon_run -l "$tmp/err7" "$tmp/h.conf" || fail "healthy run: $(cat "$tmp/err7")"
grep -q "the event log's last alarm was acknowledged at danger" "$tmp/err7" ||
	fail "run 7 did not restore the ack: $(cat "$tmp/err7")"
grep -q "the danger acknowledged before the restart lapses: 3 diagnosed blocks at ok" "$tmp/err7" ||
	fail "the restored ack did not lapse: $(cat "$tmp/err7")"
# 8: nothing left to restore
gw_daemon_run -l "$tmp/err8" "$tmp/h.conf" || fail "healthy run: $(cat "$tmp/err8")"
if grep -q "last alarm was acknowledged" "$tmp/err8"; then
	fail "a lapsed ack was restored again: $(cat "$tmp/err8")"
fi
echo "restored ack lapsed after 3 ok blocks of a healthy run, not restored after it"
