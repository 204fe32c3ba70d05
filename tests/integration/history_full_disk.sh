# A full disk under the history: the state directory on a 6 MB tmpfs (a private mount
# namespace), a real-time replay writing its history every 200 ms. Once rows are stored the
# disk is filled: the writes fail with a counted error (status history: ok false, errors,
# last_error "No space left on device", dropped), processing and publishing go on (features
# seq without a gap); when the filler goes the writes resume within a few batches (ok true,
# written grows) and the stop writes its last batch. PRAGMA integrity_check is ok at the end
# and the rows from before the outage and after it are there.
if [ -z "${GW_IN_NS:-}" ]; then
	if [ "$(id -u)" = 0 ]; then ns="unshare -m"; else ns="unshare -rm"; fi
	GW_IN_NS=1 exec $ns sh "$0" "$@"
fi
. tests/integration/lib/common.sh

"$GW" simulate -p steady:2400 -d 16 -r 8192 -n 0.1 -s 7 -C healthy \
	--start 2025-03-01T06:00:00Z -o "$tmp/rec.wav" >/dev/null 2>&1 || fail "simulate"
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
conf_set "$tmp/g.conf" publish status_interval_s 0.2
conf_set "$tmp/g.conf" analysis block_carrier_revs 2
conf_set "$tmp/g.conf" history batch_ms 200
conf_set "$tmp/g.conf" capture enabled false
mkdir -p "$tmp/state"
mount -t tmpfs -o size=6m,mode=0750 tmpfs "$tmp/state" || fail "cannot mount a tmpfs"
umount_state() { umount "$tmp/state" 2>/dev/null || true; }
trap 'umount_state; cleanup' EXIT

gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 40
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
# status.history.written > 0 in what the subscriber got: rows are on disk
until_status() { # PYTHON-CONDITION-ON-h SECONDS
	$PY - "$tmp/msgs.jsonl" "$1" "$2" <<'PYEOF' || fail "no status with $2 within $3 s: $(tail -n 5 "$tmp/err")"
import json, sys, time
path, cond, secs = sys.argv[1], sys.argv[2], float(sys.argv[3])
end = time.time() + secs
while time.time() < end:
    for l in open(path).read().splitlines():
        try:
            m = json.loads(l)
        except ValueError:
            continue
        h = m["msg"].get("history") if m["topic"].startswith("status.") else None
        if h and eval(cond, {"h": h}):
            sys.exit(0)
    time.sleep(0.1)
sys.exit(1)
PYEOF
}
until_status 'h["written"] > 5' 10
dd if=/dev/zero of="$tmp/state/filler" bs=64k 2>/dev/null || true # until ENOSPC
[ "$(df --output=avail "$tmp/state" | tail -1)" -eq 0 ] || fail "tmpfs not full: $(df "$tmp/state")"
until_status 'not h["ok"] and "No space left on device" in (h["last_error"] or "")' 10
sleep 1 # an outage of a few batches
rm "$tmp/state/filler"
until_status 'h["ok"] and h["errors"] > 0' 10
sleep 1
gw_daemon_stop TERM || fail "gearwatchd exit $?: $(cat "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
grep -q "history: .*No space left on device" "$tmp/err" || fail "the failing history is not logged: $(cat "$tmp/err")"
grep -q "history: $tmp/state/history.sqlite is written again" "$tmp/err" || fail "no recovery logged: $(cat "$tmp/err")"

$PY - "$tmp" <<'PYEOF'
import json, sqlite3, sys
tmp = sys.argv[1]
db = sqlite3.connect("file:%s/state/history.sqlite?mode=ro" % tmp, uri=True)
assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
stored = {t for (t,) in db.execute("SELECT p.t_ms FROM points p JOIN series s ON s.id = p.series"
                                   " WHERE s.name = 'rpm_mean'")}
msgs = [json.loads(l) for l in open(tmp + "/msgs.jsonl")]
feats = [m["msg"] for m in msgs if m["topic"].startswith("features.")]
status = [m["msg"] for m in msgs if m["topic"].startswith("status.")]
assert [f["seq"] for f in feats] == list(range(len(feats))), "publishing lost messages"
during = [s["history"] for s in status if not s["history"]["ok"]]
assert during and during[-1]["errors"] >= 1, during[-1:]
final = status[-1]["history"]
assert status[-1]["final"] and final["ok"], final
assert final["dropped"] > 0 and final["errors"] >= during[-1]["errors"], final
assert final["written"] > during[-1]["written"], (final, during[-1])      # resumed
kept = [f for f in feats if f["time_ms"] in stored]
gone = [f for f in feats if f["time_ms"] not in stored]
assert gone, "nothing was lost during the outage"
first_gone, last_gone = gone[0]["seq"], gone[-1]["seq"]
assert any(f["seq"] < first_gone for f in kept) and any(f["seq"] > last_gone for f in kept), \
    ([f["seq"] for f in kept], first_gone, last_gone)
print("full disk: %d history errors (%s), %d items dropped, %d features lost to the outage, "
      "%d stored before and after it; integrity ok; publishing without a gap (%d features)"
      % (final["errors"], during[-1]["last_error"], final["dropped"], len(gone), len(kept), len(feats)))
PYEOF
