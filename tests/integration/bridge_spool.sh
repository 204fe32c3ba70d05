#!/bin/sh
# The bridge killed -9 during a broker outage loses nothing it had spooled: gearwatchd replays
# 12 s at its pace into a bridge whose broker is down from the start; at 7 s the bridge is
# killed (SIGKILL) and the records of its spool are read here, by the documented format
# (io/spool.h, tools/bridge.h), independently of the bridge; a new bridge on the same state
# directory then meets the broker when it comes up, and a persistent subscriber must receive
# every spooled message exactly once, and in order per topic.
. tests/integration/lib/common.sh
. tests/integration/lib/bridge.sh

secs=12
$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds $secs --fault spall >/dev/null
replay_conf "$tmp/g.conf" "$tmp/r.wav"
conf_set "$tmp/g.conf" source realtime true
port=$(free_tcp_port)
cat >>"$tmp/g.conf" <<EOF
[mqtt]
host = 127.0.0.1
port = $port
site = plant1
client_id = bridge-kill
[bridge]
state_directory = $tmp/bridge
EOF
mosq_conf "$tmp/mosq.conf" "$port"
# the subscriber's session first, then the broker goes down before anything is published
mosq_start "$tmp/mosq.conf" "$port"
$PY "$LIB/mqtt_sub.py" 127.0.0.1 "$port" "$tmp/sub.jsonl" --topic 'gearwatch/plant1/testrig/#' \
	--client-id kill-sub --persistent --ready "$tmp/sub.ready" --stop "$tmp/sub.stop" \
	--timeout 60 &
sub_pid=$!
pids="$pids $sub_pid"
wait_file "$tmp/sub.ready" 10
mosq_stop

bridge_start "$tmp/g.conf"
wait_file "$tmp/bridge/status.json" 10
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
sleep 7
kill -KILL "$bridge_pid"
wait "$bridge_pid" 2>/dev/null || true
# what the killed bridge had spooled, read from its files
$PY - "$tmp/bridge" >"$tmp/spooled.json" <<'PYEOF'
import glob, json, os, struct, sys, zlib
d = sys.argv[1]
cursor = int(open(os.path.join(d, "cursor-mqtt")).read() or 0) if os.path.exists(os.path.join(d, "cursor-mqtt")) else 0
kinds = ["alarm", "features", "status", "levels"]
out = []
for seg in sorted(glob.glob(os.path.join(d, "spool-*.seg"))):
    b = open(seg, "rb").read()
    off = 0
    while off + 24 <= len(b):
        magic, n, rid, cls = struct.unpack_from("<IIQB", b, off)
        crc, = struct.unpack_from("<I", b, off + 20)
        if magic != 0x31535747 or off + 24 + n > len(b):
            break
        p = b[off + 24: off + 24 + n]
        assert zlib.crc32(b[off + 8: off + 20] + p) == crc, "CRC of record %d" % rid
        ver, kind, ml, flags, run, seq, t = struct.unpack_from("<BBBBqqq", p, 0)
        machine = p[28:28 + ml].decode()
        msg = json.loads(p[28 + ml:])
        assert msg["seq"] == seq and msg["machine"] == machine
        if rid > cursor:
            out.append([kinds[kind], seq])
        off += 24 + n
print(json.dumps(out))
PYEOF
mosq_start "$tmp/mosq.conf" "$port"
bridge_start "$tmp/g.conf"
gw_daemon_wait $((secs + 30)) || fail "gearwatchd exit $?: $(tail -n 5 "$tmp/d.err")"
sleep 1
bridge_wait_drained "$tmp/bridge" mqtt levels 1 20
kill -TERM "$bridge_pid"
wait "$bridge_pid" || fail "the bridge's exit status on SIGTERM: $?"
sleep 0.3
touch "$tmp/sub.stop"
wait "$sub_pid" || fail "the persistent subscriber failed"

$PY - "$tmp/spooled.json" "$tmp/sub.jsonl" "$bridge_log" <<'PYEOF'
import json, sys
spooled = [tuple(x) for x in json.load(open(sys.argv[1]))]
sub = [json.loads(l) for l in open(sys.argv[2])]
log = open(sys.argv[3]).read()
def want(cond, what):
    assert cond, "%s\nbridge log:\n%s" % (what, log[-3000:])
got = [(m["topic"].rsplit("/", 1)[1], json.loads(m["payload"])["seq"]) for m in sub
       if not m["topic"].endswith("/online")]
want(len([s for s in spooled if s[0] == "levels"]) >= 5, "the killed bridge had spooled %s" % spooled)
missing = [s for s in spooled if s not in got]
want(not missing, "spooled before the kill, never delivered: %s" % missing)
want(len(got) == len(set(got)), "delivered twice: %s" % sorted(g for g in got if got.count(g) > 1))
for k in ("levels", "status", "features", "alarm"):
    seqs = [s for kk, s in got if kk == k]
    want(seqs == sorted(seqs), "%s out of order: %s" % (k, seqs))
want(log.count("site plant1, client bridge-kill") == 2, "two bridge starts in the log")
print("killed -9 during an outage with %d messages spooled (%d levels): all delivered once, in "
      "order, by the next bridge (%d messages in all)" %
      (len(spooled), len([s for s in spooled if s[0] == "levels"]), len(got)))
PYEOF
