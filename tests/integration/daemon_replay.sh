# End to end: a simulated spalled-planet recording (and a healthy one) replayed through
# gearwatchd as fast as possible, received by a real ZeroMQ subscriber, content asserted.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/spall.wav" --seconds 12 --fault spall
$PY "$LIB/gen_recording.py" "$tmp/healthy.wav" --seconds 12 --fault none

run() { # run NAME RECORDING
	replay_conf "$tmp/$1.conf" "$2"
	gw_daemon_collect "$tmp/$1.jsonl" "$tmp/$1.conf"
	cp "$tmp/state/events.jsonl" "$tmp/$1.events"
	rm -rf "$tmp/state"
}
run spall "$tmp/spall.wav"
run healthy "$tmp/healthy.wav"

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]

def load(name):
    return [json.loads(l) for l in open("%s/%s.jsonl" % (tmp, name))]

def check_common(msgs):
    seqs = {}
    for m in msgs:
        t, b = m["topic"], m["msg"]
        assert b["schema"] == 1, b
        assert b["topic"] == t and b["machine"] == "testrig", b
        assert t.split(".")[0] in ("alarm", "features", "status", "levels"), t
        assert b["wall_time"].endswith("Z") and isinstance(b["wall_time_ms"], int), b
        assert "stream_time_s" in b, b
        seqs.setdefault(t, []).append(b["seq"])
    for t, s in seqs.items():
        assert s == list(range(s[0], s[0] + len(s))), (t, s)   # no loss, in order
    # the subscriber was there before the first alarm and features message
    assert seqs["features.testrig"][0] == 0 and seqs["alarm.testrig"][0] == 0, seqs

for name, faulty in (("spall", True), ("healthy", False)):
    msgs = load(name)
    check_common(msgs)
    feats = [m["msg"] for m in msgs if m["topic"] == "features.testrig"]
    alarms = [m["msg"] for m in msgs if m["topic"] == "alarm.testrig"]
    final = msgs[-1]["msg"]
    # 12 s at 890 rpm is 35.2 carrier revolutions: four blocks of 8
    assert len(feats) == 4, len(feats)
    ends = [f["block"]["t_end_s"] for f in feats]
    assert ends == sorted(ends) and 10.5 < ends[-1] <= 12.0, ends
    for f in feats:
        assert abs(f["rpm"]["mean"] - 890) < 890 * 0.005, f["rpm"]
        assert abs(f["block"]["carrier_revs"] - 8) < 0.01, f["block"]
        for k in ("ring_a.rms", "ring_b.rms", "ring_a.kurtosis", "rpm_mean", "ring_a.fm4"):
            assert isinstance(f["features"][k], float), (k, f["features"].get(k))
        kurt = f["features"]["ring_a.kurtosis"]
        assert (kurt > 6) if faulty else (kurt < 4), kurt
    assert final["final"] and final["state"] == "stopped", final
    assert final["source"]["frames"] == 12 * 25600 and final["source"]["gaps"] == 0, final
    assert final["processing"]["results"] == 4 and final["ring"]["dropped_blocks"] == 0, final
    assert final["publish"]["features"] == 4 and final["publish"]["errors"] == 0, final
    # and beside the blocks, one levels message a second of stream
    levels = [m["msg"] for m in msgs if m["topic"] == "levels.testrig"]
    assert [l["stream_time_s"] for l in levels] == [float(k) for k in range(1, 13)], levels
    assert final["publish"]["levels"] == 12 and final["operating_state"] == "steady", final
    changes = [a for a in alarms if a["change"]]
    events = [json.loads(l) for l in open("%s/%s.events" % (tmp, name))]
    assert events[0]["event"] == "start" and events[-1]["event"] == "stop", events
    assert events[-1]["reason"] == "end of input", events[-1]
    logged = [e for e in events if e["event"] == "alarm"]
    if faulty:
        assert len(changes) == 1 and changes[0]["state"] == "danger", changes
        assert changes[0]["previous"] == "ok", changes
        r = changes[0]["rules"][0]
        assert r["feature"] == "ring_a.kurtosis" and r["level"] == "danger" and r["value"] > 6, r
        assert alarms[-1]["state"] == "danger" and final["alarm_state"] == "danger"
        # the event log holds the published alarm, same sequence number
        assert len(logged) == 1 and logged[0]["seq"] == changes[0]["seq"], logged
    else:
        assert not changes and alarms[-1]["state"] == "ok" and not logged, changes
print("replay end to end: OK")
PYEOF

# The simulator's recordings (gearwatch simulate, the shipped planar model): a spalled planet
# raises the crest factor of the ring sensors by about 40 % (2.5 healthy, 3.6 spalled at
# 890 rpm: each pass of the spall rings the modes), which a crest alarm on ring_a turns into
# danger (persist_blocks = 2) after one on ring_b (persist_blocks = 1) raises alert; the
# healthy run stays ok.
for c in spall healthy; do
	"$GW" simulate --profile steady:890 --condition "$c" --rate 25600 --duration 12 \
		--noise 0.01 -o "$tmp/sim_$c.wav" 2>/dev/null || fail "gearwatch simulate $c"
	replay_conf "$tmp/sim_$c.conf" "$tmp/sim_$c.wav" "[alarm.crest]" "feature = ring_a.crest" \
		"alert = 3.0" "danger = 3.3" "persist_blocks = 2"
	conf_set "$tmp/sim_$c.conf" alarm.crest_b feature ring_b.crest
	conf_set "$tmp/sim_$c.conf" alarm.crest_b alert 3.0
	conf_set "$tmp/sim_$c.conf" alarm.crest_b danger 10
	conf_set "$tmp/sim_$c.conf" alarm.crest_b persist_blocks 1
	gw_daemon_collect "$tmp/sim_$c.jsonl" "$tmp/sim_$c.conf"
	rm -rf "$tmp/state"
done
$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
for c in ("spall", "healthy"):
    msgs = [json.loads(l) for l in open("%s/sim_%s.jsonl" % (tmp, c))]
    feats = [m["msg"] for m in msgs if m["topic"] == "features.testrig"]
    alarms = [m["msg"] for m in msgs if m["topic"] == "alarm.testrig"]
    assert len(feats) == 4, len(feats)
    for f in feats:
        assert abs(f["rpm"]["mean"] - 890) < 4.5, f["rpm"]
        crest = f["features"]["ring_a.crest"]
        assert (crest > 3.3) if c == "spall" else (crest < 2.8), (c, crest)
    changes = [a for a in alarms if a["change"]]
    if c == "spall":
        # the ring_b rule (persist_blocks = 1) raises alert at the first block, the ring_a
        # rule (persist_blocks = 2) danger at the second: the state is the highest rule
        assert [a["state"] for a in changes] == ["alert", "danger"], changes
        assert abs(changes[0]["stream_time_s"] - feats[0]["block"]["t_end_s"]) < 1e-6, changes
        assert abs(changes[1]["stream_time_s"] - feats[1]["block"]["t_end_s"]) < 1e-6, changes
        crest_rule = [r for r in changes[1]["rules"] if r["alarm"] == "crest"][0]
        assert crest_rule["level"] == "danger", crest_rule
    else:
        assert not changes and alarms[-1]["state"] == "ok", alarms
print("simulated recordings: OK")
PYEOF
