# Beyond the publisher's limits: more connections than it keeps open (GW_PUB_MAX_PEERS, or
# half of RLIMIT_NOFILE: the daemon runs with 256 descriptors, so 128), then more refused
# subscriptions than libzmq should keep (GW_PUB_MAX_SUBSCRIPTIONS). Each time the publisher closes every connection and listens
# again a second later. Processing must not notice (no lost frame, every analysis block
# published), the well-behaved subscriber reconnects by itself and gets the final status,
# the log says what happened, the status counts it and the memory stays bounded.
. tests/integration/lib/common.sh

secs=14
$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds $secs >/dev/null
replay_conf "$tmp/ref.conf" "$tmp/r.wav"
gw_daemon_collect "$tmp/ref.jsonl" -t 60 -l "$tmp/ref.err" "$tmp/ref.conf"

limit=128
port=$(free_tcp_port)
gw_endpoint="tcp://127.0.0.1:$port"
replay_conf "$tmp/g.conf" "$tmp/r.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish endpoint "$gw_endpoint"

gw_collect_start "$tmp/good.jsonl" --until-final --timeout $((secs + 40))
# for the daemon and the flood (which needs limit + 50 and a few)
ulimit -Sn $((limit * 2))
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
rss_sample_start "$gw_daemon_pid" "$tmp/rss"
sleep 2
rss_before=$(tail -n 1 "$tmp/rss")
$PY "$LIB/flood.py" "$gw_endpoint" --peers $((limit + 50)) --hold 2 >"$tmp/peers.json" ||
	fail "flood.py --peers failed"
sleep 1
$PY "$LIB/flood.py" "$gw_endpoint" --subs 5000 --sub-len 40 --hold 3 >"$tmp/subs.json" ||
	fail "flood.py --subs failed"
gw_daemon_wait $((secs + 40)) || fail "gearwatchd exit $?: $(tail -n 20 "$tmp/d.err")"
gw_collect_wait || fail "the well-behaved subscriber failed"

grep -q "more than $limit connections on $gw_endpoint; closed every connection" "$tmp/d.err" ||
	fail "no warning about the connections in the log: $(tail -n 20 "$tmp/d.err")"
grep -q "more than 1024 refused subscriptions on $gw_endpoint; closed every connection" \
	"$tmp/d.err" || fail "no warning about the subscriptions in the log: $(tail -n 20 "$tmp/d.err")"
rss_limit=
[ -n "${GW_SANITIZE:-}${GW_TSAN:-}" ] || rss_limit=$((rss_before + ${GW_FLOOD_RSS_MB:-25} * 1024))
$PY - "$tmp/ref.jsonl" "$tmp/good.jsonl" "$tmp/rss" "$rss_before" "$rss_limit" "$limit" <<'PYEOF'
import json, sys
ref = [json.loads(l) for l in open(sys.argv[1])]
got = [json.loads(l) for l in open(sys.argv[2])]
rss = [int(l) for l in open(sys.argv[3]) if l.strip()]
before, limit = int(sys.argv[4]), int(sys.argv[5]) if sys.argv[5] else None
final_ref, final = ref[-1]["msg"], got[-1]["msg"]
assert final["final"], final
src = final["source"]
assert src["lost_frames"] == 0 and src["gaps"] == 0, src
assert src["frames"] == final_ref["source"]["frames"], (src, final_ref["source"])
n_ref = sum(1 for m in ref if m["topic"].startswith("features."))
assert n_ref >= 3, "the reference gives %d analysis blocks" % n_ref
pub = final["publish"]
assert pub["features"] == n_ref, "%d analysis blocks published, %d without the flood" % (
    pub["features"], n_ref)
conn = pub["connections"]
assert conn["limit"] == int(sys.argv[6]), conn
assert conn["closed_all"]["connections"] >= 1, conn
assert conn["closed_all"]["refused_subscriptions"] >= 1, conn
assert conn["accepted"] > conn["limit"], conn
assert pub["refused_subscriptions"]["foreign"] > 1024, pub
# the subscriber was closed with the others, came back and had the rest
assert conn["open"] >= 1 and pub["subscriptions"] >= 1, pub
if limit is not None:
    assert max(rss) <= limit, "RSS grew to %d kB (limit %d)" % (max(rss), limit)
print("over the limits: every connection closed %d times for too many, %d times for too many "
      "refused subscriptions; 0 lost frames, %d analysis blocks published, RSS %d -> max %d kB"
      % (conn["closed_all"]["connections"], conn["closed_all"]["refused_subscriptions"],
         pub["features"], before, max(rss)))
PYEOF
