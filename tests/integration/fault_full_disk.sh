# A full disk: the state directory on a 2 MB tmpfs (a private mount namespace), filled up
# before gearwatchd starts on a real-time replay of a planet spall. The event log fails:
# reported (log message, status eventlog.ok false, lost_events counting), the event capture
# of the alarm fails and is reported (capture_error, no partial file left), the ack reply
# says logged: false; processing and publishing go on (features seq 0..N-1, no gap). When
# the filler is deleted, logging resumes within a second with a "log_resumed" record that
# says how many events were lost, and the stop record goes in.
if [ -z "${GW_IN_NS:-}" ]; then
	# root: a private mount namespace; otherwise a user namespace may mount a tmpfs too
	if [ "$(id -u)" = 0 ]; then ns="unshare -m"; else ns="unshare -rm"; fi
	GW_IN_NS=1 exec $ns sh "$0" "$@"
fi
. tests/integration/lib/common.sh

"$GW" simulate -p steady:2400 -d 8 -r 8192 -n 0.1 -s 7 -C spall --spall-severity 1 \
	-o "$tmp/spall.wav" >/dev/null 2>&1 || fail "simulate"
replay_conf "$tmp/g.conf" "$tmp/spall.wav" "[signatures]" "path = $(pwd)/etc/signatures.json" \
	"[capture]" "enabled = true" "pre_s = 1" "post_s = 1" "quota_mb = 50"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
mkdir -p "$tmp/state"
mount -t tmpfs -o size=2m,mode=0750 tmpfs "$tmp/state" || fail "cannot mount a tmpfs"
umount_state() { umount "$tmp/state" 2>/dev/null || true; }
trap 'umount_state; cleanup' EXIT
dd if=/dev/zero of="$tmp/state/filler" bs=64k 2>/dev/null || true # until ENOSPC
[ "$(df --output=avail "$tmp/state" | tail -1)" -eq 0 ] || fail "tmpfs not full: $(df "$tmp/state")"

gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
gw_daemon_ready "$tmp/state/control.sock" 10
i=0
until timeout 5 "$GW" ctl -c "$tmp/g.conf" ack >"$tmp/ack" 2>&1; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "no alarm to acknowledge after 10 s: $(cat "$tmp/ack")"
	sleep 0.1
done
sleep 0.6 # a status message during the outage
rm "$tmp/state/filler"
i=0
until grep -q "is writable again" "$tmp/err"; do
	i=$((i + 1))
	[ $i -gt 40 ] && fail "logging did not resume: $(cat "$tmp/err")"
	sleep 0.1
done
sleep 0.6 # a status message after the recovery
# at least 3 blocks published (the alarm, and so the ack, comes with the first 1 s block)
i=0
until [ "$(grep -c 'features\.testrig' "$tmp/msgs.jsonl" 2>/dev/null)" -ge 3 ]; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "fewer than 3 features messages after 10 s"
	sleep 0.1
done
gw_daemon_stop TERM || fail "gearwatchd exit $?: $(cat "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
cat "$tmp/err"
cp "$tmp/state/events.jsonl" "$tmp/events.jsonl"
ls "$tmp/state" >"$tmp/files"
grep -q "cannot append to $tmp/state/events.jsonl: No space left on device" "$tmp/err" ||
	fail "the failing log is not reported"
grep -q "event capture: " "$tmp/err" || fail "the failing capture is not reported"

$PY - "$tmp" <<'PYEOF'
import json, sys
tmp = sys.argv[1]
raw = open(tmp + "/events.jsonl").read()
assert raw.endswith("\n"), raw[-100:]
events = [json.loads(l) for l in raw.splitlines()]            # no torn line
kinds = [e["event"] for e in events]
assert kinds[0] == "log_resumed" and kinds[-1] == "stop", kinds  # start, alarms, ack lost
resumed = events[0]
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
status = [m["msg"] for m in msgs if m["topic"].startswith("status.")]
during = [s for s in status if not s["eventlog"]["ok"]]
assert during, "no status said the log was failing"
assert during[-1]["eventlog"]["error"] == "No space left on device", during[-1]["eventlog"]
assert during[-1]["eventlog"]["lost_in_outage"] >= 3, during[-1]["eventlog"]
final = status[-1]
assert final["final"] and final["eventlog"]["ok"], final["eventlog"]
lost = final["eventlog"]["lost_events"]
assert resumed["lost_events"] == lost == during[-1]["eventlog"]["lost_in_outage"], (resumed, final["eventlog"])
assert final["eventlog"]["lost_in_outage"] == 0, final["eventlog"]

ack = json.load(open(tmp + "/ack"))
assert ack["ok"] and ack["acknowledged"] and ack["logged"] is False, ack
assert "No space left on device" in ack["log_error"], ack

alarms = [m["msg"] for m in msgs if m["topic"].startswith("alarm.")]
ups = [a for a in alarms if a["diagnosis_state"] != "ok"]
assert ups and all(a.get("capture_error") for a in ups), ups[:1]
assert all(a["capture"] is None for a in ups), [a["capture"] for a in ups]
files = open(tmp + "/files").read().split()
assert not [f for f in files if f.startswith("capture-")], files   # no partial capture left

feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
assert [f["seq"] for f in feats] == list(range(len(feats))), [f["seq"] for f in feats]
assert len(feats) == final["processing"]["results"] >= 3, (len(feats), final["processing"])
changes = [a for a in alarms if a["change"]]
assert lost == 1 + len(changes), (lost, len(changes))     # the start record + every change
print("full disk: %d events lost (the start record and %d alarm changes incl. the ack), "
      "reported in log_resumed; %d features published without a gap; capture failure "
      "reported: %s" % (lost, len(changes), len(feats), ups[0]["capture_error"]))
PYEOF
