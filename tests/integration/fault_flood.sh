# The publish port under attack, as issue 18 found it: during a paced replay of a 30 s
# recording published on a loopback TCP port, one XSUB peer sends 5000 subscriptions of
# random bytes (up to 300: ZMQ_MAXMSGSIZE ends it), another 1000 short enough to reach the
# subscription filter, 300 connections send garbage instead of a ZMTP greeting, 200 stay
# silent and a SUB never reads. Meanwhile the control socket is flooded too (8 silent
# connections, then oversized, NUL-laden and malformed requests), and `gearwatch ctl status`
# must still be answered (it asks again when the daemon is busy). Processing must not notice: no lost frame, no gap, every analysis block
# of the same recording replayed without the flood, the same features, the status cadence
# kept for a well-behaved subscriber, the foreign subscriptions refused and counted, and the
# daemon's memory bounded (GW_FLOOD_RSS_MB above what it had before the flood, 25 MB unless
# told; not checked under the sanitizers, whose allocators keep what is freed).
. tests/integration/lib/common.sh

secs=30
$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds $secs --fault spall >/dev/null

# The reference: the same recording, as fast as it goes, nobody in the way.
replay_conf "$tmp/ref.conf" "$tmp/r.wav"
gw_daemon_collect "$tmp/ref.jsonl" -t 60 -l "$tmp/ref.err" "$tmp/ref.conf"

port=$(free_tcp_port)
gw_endpoint="tcp://127.0.0.1:$port"
replay_conf "$tmp/g.conf" "$tmp/r.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish endpoint "$gw_endpoint"

gw_collect_start "$tmp/good.jsonl" --until-final --timeout $((secs + 40))
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
rss_sample_start "$gw_daemon_pid" "$tmp/rss"
sleep 2
rss_before=$(tail -n 1 "$tmp/rss")
$PY "$LIB/flood.py" "$gw_endpoint" --subs 5000 --garbage 300 --idle 200 --stuck \
	--hold $((secs - 6)) --ready "$tmp/flooded" >"$tmp/flood.json" &
flood_pid=$!
$PY "$LIB/flood.py" "$gw_endpoint" --subs 1000 --sub-len 40 --seed 2 --hold $((secs - 6)) \
	>"$tmp/flood2.json" &
flood2_pid=$!
pids="$pids $flood_pid $flood2_pid"
gw_daemon_ready "$tmp/state/control.sock"
$PY - "$tmp/state/control.sock" "$GW" "$tmp/g.conf" >"$tmp/ctl.json" <<'PYEOF' || fail "control flood"
import json, socket, subprocess, sys, time
path, gw, conf = sys.argv[1:4]
def conn():
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    return s
def ctl():
    t = time.monotonic()
    r = subprocess.run([gw, "ctl", "-c", conf, "status"], capture_output=True, text=True)
    return {"rc": r.returncode, "s": round(time.monotonic() - t, 3), "ok": '"ok":true' in r.stdout}
out = {}
silent = [conn() for _ in range(8)]           # every slot taken, saying nothing
busy = conn()
out["busy_reply"] = busy.recv(512).decode()
out["ctl_while_busy"] = ctl()
for s in silent:
    out.setdefault("silent_replies", []).append(s.recv(512).decode())
bad = [b"x" * 300, b"status\0\n", b"ack now please\n", b"\xff\xfe\n", b"\n"]
for i in range(100):
    s = conn()
    s.sendall(bad[i % len(bad)])
    out.setdefault("bad_replies", set()).add(s.recv(512).decode().split(" (expected")[0])
    s.close()
out["bad_replies"] = sorted(out["bad_replies"])
out["ctl_after"] = ctl()
print(json.dumps(out))
PYEOF
gw_daemon_wait $((secs + 40)) || fail "gearwatchd exit $?: $(tail -n 20 "$tmp/d.err")"
gw_collect_wait || fail "the well-behaved subscriber failed"
wait "$flood_pid" || fail "flood.py failed"
wait "$flood2_pid" || fail "flood.py --sub-len 40 failed"
[ -e "$tmp/flooded" ] || fail "the flood was not sent"

rss_limit=
[ -n "${GW_SANITIZE:-}${GW_TSAN:-}" ] || rss_limit=$((rss_before + ${GW_FLOOD_RSS_MB:-25} * 1024))
$PY - "$tmp/ref.jsonl" "$tmp/good.jsonl" "$tmp/rss" "$rss_before" "$rss_limit" "$tmp/flood.json" \
	"$tmp/ctl.json" <<'PYEOF'
import json, sys
ref = [json.loads(l) for l in open(sys.argv[1])]
got = [json.loads(l) for l in open(sys.argv[2])]
rss = [int(l) for l in open(sys.argv[3]) if l.strip()]
before, limit = int(sys.argv[4]), int(sys.argv[5]) if sys.argv[5] else None
flood = json.loads(open(sys.argv[6]).read())
ctl = json.loads(open(sys.argv[7]).read())
assert flood["subs"] == 5000 and flood["garbage"] + flood["idle"] == 500, flood

def features(msgs):
    return [(m["msg"]["block"], m["msg"]["features"]) for m in msgs
            if m["topic"].startswith("features.")]

final_ref, final = ref[-1]["msg"], got[-1]["msg"]
assert final["final"], final
src = final["source"]
assert src["lost_frames"] == 0 and src["gaps"] == 0, src
assert src["frames"] == final_ref["source"]["frames"], (src, final_ref["source"])
assert final["ring"]["dropped_blocks"] == 0, final["ring"]
fr, fg = features(ref), features(got)
assert len(fr) >= 8, "the reference gives %d analysis blocks" % len(fr)
assert fg == fr, "%d analysis blocks under the flood, %d without" % (len(fg), len(fr))
pub = final["publish"]
# nearly all the short random subscriptions are foreign; the long ones never get that far
assert pub["refused_subscriptions"]["foreign"] > 900, pub
conn = pub["connections"]
assert conn["accepted"] >= 504 and conn["handshake_failed"] >= 200, conn
assert conn["closed_all"] == {"connections": 0, "refused_subscriptions": 0}, conn
assert conn["accept_failed"] == 0, conn
assert pub["queue"]["dropped"]["features"] == 0, pub["queue"]
# the well-behaved subscriber's status messages: every status_interval_s (0.5 s), late by
# at most one more
status = [m["recv_s"] for m in got if m["topic"].startswith("status.")]
worst = max(b - a for a, b in zip(status, status[1:]))
assert worst <= 1.5, "a %.2f s silence between status messages" % worst
# the control socket: the ninth is told it is busy, the silent ones time out, the bad ones
# are refused for what they are, and gearwatch ctl gets its answer through all of it
assert "busy: 8 requests are being read" in ctl["busy_reply"], ctl
assert all("no complete request within 200 ms" in r for r in ctl["silent_replies"]), ctl
for want in ("request longer than 256 bytes", "a NUL byte in the request",
             "ack: too many arguments", "unknown command", "empty command"):
    assert any(want in r for r in ctl["bad_replies"]), (want, ctl["bad_replies"])
for k in ("ctl_while_busy", "ctl_after"):
    assert ctl[k]["rc"] == 0 and ctl[k]["ok"], ctl
c = final["control"]
assert c["served"] >= 2 and c["timed_out"] >= 8 and c["refused_busy"] >= 2, c
assert c["oversize"] >= 20 and c["malformed"] >= 80, c
line = ("flood survived: %d analysis blocks as without it, 0 lost frames, status at most "
        "%.2f s apart, %d foreign subscriptions refused, RSS %d -> max %d kB; control socket: "
        "%d refused, ctl answered in %.2f s while busy"
        % (len(fg), worst, pub["refused_subscriptions"]["foreign"], before, max(rss),
           c["malformed"] + c["timed_out"] + c["refused_busy"], ctl["ctl_while_busy"]["s"]))
if limit is not None:
    assert max(rss) <= limit, "RSS grew to %d kB (limit %d)" % (max(rss), limit)
print(line)
PYEOF
