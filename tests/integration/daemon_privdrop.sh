# [daemon] user: started as root, gearwatchd becomes that user before it opens anything (its
# uid, gid and groups in /proc, the event log and the ipc socket owned by it), a reload that
# changes the user is refused, an unknown user is a configuration error, and running as root
# without one is warned about. Not run as root, only the non-root rules are checked.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 6
chmod 755 "$tmp"
mkdir "$tmp/run"

if [ "$(id -u)" != 0 ]; then
	replay_conf "$tmp/me.conf" "$tmp/rec.wav"
	conf_set "$tmp/me.conf" daemon user "$(id -un)"
	"$GWD" --check-config --config "$tmp/me.conf" || fail "own user refused"
	conf_set "$tmp/me.conf" daemon user root
	if gw_daemon_run -l "$tmp/err" "$tmp/me.conf"; then fail "became root"; fi
	grep -q "cannot become 'root' (uid 0) without root" "$tmp/err" || fail "$(cat "$tmp/err")"
	echo "not root: only the non-root rules checked"
	exit 0
fi
nobody_uid=$(id -u nobody)
nobody_gid=$(id -g nobody)
chown nobody "$tmp/run"

replay_conf "$tmp/g.conf" "$tmp/rec.wav"
gw_endpoint="ipc://$tmp/run/pub.sock"
conf_set "$tmp/g.conf" daemon user nobody
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish endpoint "$gw_endpoint"
"$GWD" --check-config --config "$tmp/g.conf" || fail "--check-config refused user = nobody"
gw_collect_start "$tmp/msgs.jsonl" --until-final --timeout 30
gw_daemon_start -l "$tmp/err" "$tmp/g.conf"
gw_daemon_ready "$tmp/state/events.jsonl" 10
sleep 1
uids=$(awk '/^Uid:/ { print $2, $3, $4, $5 }' "/proc/$gw_daemon_pid/status")
gids=$(awk '/^Gid:/ { print $2, $3, $4, $5 }' "/proc/$gw_daemon_pid/status")
groups=$(awk '/^Groups:/ { $1 = ""; print }' "/proc/$gw_daemon_pid/status")
[ "$uids" = "$nobody_uid $nobody_uid $nobody_uid $nobody_uid" ] || fail "uids: $uids"
[ "$gids" = "$nobody_gid $nobody_gid $nobody_gid $nobody_gid" ] || fail "gids: $gids"
for g in $groups; do
	[ "$g" = 0 ] && fail "still in group root: $groups"
done
[ "$(stat -c %U "$tmp/state")" = nobody ] || fail "state directory not given to nobody"
[ "$(stat -c %U "$tmp/state/events.jsonl")" = nobody ] || fail "event log not nobody's"
[ "$(stat -c %U "$tmp/run/pub.sock")" = nobody ] || fail "ipc socket not nobody's"

conf_set "$tmp/g.conf" daemon user daemon
kill -HUP "$gw_daemon_pid"
gw_daemon_wait || fail "gearwatchd exit $?: $(cat "$tmp/err")"
gw_collect_wait || fail "subscriber failed"
grep -q "reload refused, the running configuration stays: $tmp/g.conf: \[daemon\] user: changed from 'nobody' to 'daemon'; a new user takes a restart" "$tmp/err" ||
	fail "user change not refused: $(cat "$tmp/err")"
grep -q "running as root" "$tmp/err" && fail "warned about root after dropping it"
$PY - "$tmp" <<'PYEOF'
import json, sys
msgs = [json.loads(l) for l in open(sys.argv[1] + "/msgs.jsonl")]
n = sum(m["topic"].startswith("features.") for m in msgs)
assert n >= 2, n
st = msgs[-1]["msg"]
assert st["final"] and st["reload"] == {"done": 0, "refused": 1}, st
print("ran as nobody:", sum(m["topic"].startswith("features.") for m in msgs), "features messages")
PYEOF

# an unknown user is a configuration error, at --check-config and at start
conf_set "$tmp/g.conf" daemon user no-such-user-gw
if "$GWD" --check-config --config "$tmp/g.conf" 2>"$tmp/err"; then fail "unknown user accepted"; fi
grep -qx "gearwatchd: $tmp/g.conf: \[daemon\] user: no such user 'no-such-user-gw'" "$tmp/err" ||
	grep -q "$tmp/g.conf: \[daemon\] user: no such user 'no-such-user-gw'" "$tmp/err" ||
	fail "unknown user message: $(cat "$tmp/err")"
if gw_daemon_run -l "$tmp/err" "$tmp/g.conf"; then fail "started with an unknown user"; fi
grep -q "no such user 'no-such-user-gw'" "$tmp/err" || fail "start message: $(cat "$tmp/err")"
conf_set "$tmp/g.conf" daemon user root
if gw_daemon_run -l "$tmp/err" "$tmp/g.conf"; then fail "started with user = root"; fi
grep -q "'root' is root; name an unprivileged user" "$tmp/err" || fail "root: $(cat "$tmp/err")"

# no user, started as root: it runs, with a warning
conf_unset "$tmp/g.conf" daemon user
conf_set "$tmp/g.conf" source realtime false
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
gw_daemon_run -l "$tmp/err" "$tmp/g.conf" || fail "root run failed: $(cat "$tmp/err")"
grep -q "running as root; set \[daemon\] user" "$tmp/err" || fail "no warning about root"
echo "privileges dropped, user change refused, unknown user and root refused: OK"
