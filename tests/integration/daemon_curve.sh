# Encrypted publishing: gearwatchd with CURVE and its ZAP handler replays a short recording in
# real time. An allowed Python client receives features, `gearwatch subscribe` with keys
# receives them too; a client with an unknown key and a plaintext client receive nothing and
# the status counts the refused handshakes; SIGHUP with a new allowed list lets the new key in;
# a new key pair on the same endpoint needs a restart; --check-config names the bad key line, the open secret key file and the plaintext remote
# endpoint.
. tests/integration/lib/common.sh
command -v tmux >/dev/null || fail "tmux is not installed (Debian package tmux)"
tm() { tmux -S "$tmp/tmux.sock" "$@"; }
trap 'tm kill-server 2>/dev/null || true; cleanup' EXIT

for k in server alice mallory bob; do
	"$GW" keygen "$tmp/$k" >/dev/null || fail "keygen $k"
done
[ "$(stat -c %a "$tmp/server.key")" = 600 ] || fail "server.key mode $(stat -c %a "$tmp/server.key")"
"$GW" keygen "$tmp/alice" 2>"$tmp/kg.err" && fail "keygen overwrote alice.key"
grep -q "alice.key: File exists (--force replaces it)" "$tmp/kg.err" || fail "$(cat "$tmp/kg.err")"
{ echo "# allowed clients"; grep -v '^#' "$tmp/alice.pub"; } >"$tmp/allowed"
chmod 644 "$tmp/allowed"

$PY "$LIB/gen_recording.py" "$tmp/rec.wav" --seconds 5 --fault spall
replay_conf "$tmp/g.conf" "$tmp/rec.wav"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish curve_secret_key_file "$tmp/server.key"
conf_set "$tmp/g.conf" publish curve_allowed_clients "$tmp/allowed"

# 1. configuration errors, each with its file (and line)
"$GWD" --config "$tmp/g.conf" --check-config >/dev/null || fail "check-config refused a good CURVE config"
cp "$tmp/allowed" "$tmp/allowed.bad"
echo "0123456789abcdefghij0123456789abcdefghi bad-length" >>"$tmp/allowed.bad"
cp "$tmp/g.conf" "$tmp/bad1.conf"
conf_set "$tmp/bad1.conf" publish curve_allowed_clients "$tmp/allowed.bad"
"$GWD" --config "$tmp/bad1.conf" --check-config 2>"$tmp/bad1.err" && fail "bad key line accepted"
grep -q "allowed.bad:3: '0123456789abcdefghij0123456789abcdefghi' has 39 characters" "$tmp/bad1.err" ||
	fail "bad key line: $(cat "$tmp/bad1.err")"
cp "$tmp/server.key" "$tmp/open.key"
chmod 644 "$tmp/open.key"
cp "$tmp/g.conf" "$tmp/bad2.conf"
conf_set "$tmp/bad2.conf" publish curve_secret_key_file "$tmp/open.key"
"$GWD" --config "$tmp/bad2.conf" --check-config 2>"$tmp/bad2.err" && fail "open secret key accepted"
grep -q "open.key: secret key file is readable or writable by group or others (mode 0644)" \
	"$tmp/bad2.err" || fail "open key: $(cat "$tmp/bad2.err")"
cp "$tmp/g.conf" "$tmp/bad3.conf"
conf_unset "$tmp/bad3.conf" publish curve_secret_key_file
conf_unset "$tmp/bad3.conf" publish curve_allowed_clients
conf_set "$tmp/bad3.conf" publish endpoint tcp://0.0.0.0:5790
"$GWD" --config "$tmp/bad3.conf" --check-config 2>"$tmp/bad3.err" && fail "plaintext remote accepted"
grep -q "bad3.conf:11: \[publish\] endpoint: 'tcp://0.0.0.0:5790' is reachable from the network" \
	"$tmp/bad3.err" || fail "plaintext remote: $(cat "$tmp/bad3.err")"

# 2. the clients subscribe first; the daemon starts with the first allowed one
ep=$gw_endpoint
gw_collect_start "$tmp/alice.jsonl" --timeout 20 --until-final \
	--server-key "$tmp/server.pub" --client-key "$tmp/alice.key"
apid=$gw_collect_pid
gw_collect_start "$tmp/mallory.jsonl" --timeout 12 \
	--server-key "$tmp/server.pub" --client-key "$tmp/mallory.key"
mpid=$gw_collect_pid
gw_collect_start "$tmp/plain.jsonl" --timeout 12
ppid=$gw_collect_pid
gw_collect_start "$tmp/bob1.jsonl" --timeout 12 \
	--server-key "$tmp/server.pub" --client-key "$tmp/bob.key"
b1pid=$gw_collect_pid
"$GW" subscribe "$ep" --server-key "$tmp/server.pub" --client-key "$tmp/alice.key" \
	--topic features --count 1 --timeout 20 >"$tmp/sub.out" 2>"$tmp/sub.err" &
spid=$!
pids="$pids $spid"
"$GW" subscribe "$ep" --server-key "$tmp/server.pub" --client-key "$tmp/mallory.key" \
	--timeout 20 >"$tmp/msub.out" 2>"$tmp/msub.err" &
mspid=$!
pids="$pids $mspid"
"$GW" subscribe "$ep" --timeout 20 >"$tmp/psub.out" 2>"$tmp/psub.err" &
pspid=$!
pids="$pids $pspid"
# gearwatch top with the unknown key, in a terminal: it must leave its screen and say why
tm -f /dev/null new-session -d -s gw -x 100 -y 24 "TERM=tmux-256color $GW top --config \
$tmp/g.conf $ep --server-key $tmp/server.pub --client-key $tmp/mallory.key; echo TOP-EXIT=\$?; sleep 30"
start=$(date +%s.%N)
# not under timeout(1), which passes on only the first SIGHUP; the replay ends by itself and
# run-tests bounds the whole test
gw_daemon_start -l "$tmp/d.err" "$tmp/g.conf"
dpid=$gw_daemon_pid

# 3. once alice receives, bob is still refused; a new list with bob, SIGHUP, and bob gets in
# (started again: libzmq ends a session that authentication refused, it does not retry)
i=0
while [ ! -s "$tmp/alice.jsonl" ]; do
	i=$((i + 1))
	[ "$i" -gt 200 ] && fail "alice received nothing: $(cat "$tmp/d.err")"
	sleep 0.05
done
# mallory's refusal in the log before the scan: the log keeps the first 5 refusals of a 10 s
# window, and a handshake of mallory's clients that came after the scan (a loaded machine)
# would find them all taken by the scan's keys
mkey=$(grep -v '^#' "$tmp/mallory.pub" | cut -d' ' -f1)
i=0
until grep -F "CURVE client $mkey refused from " "$tmp/d.err" | grep -qF "unknown client key, not in $tmp/allowed"; do
	i=$((i + 1))
	[ "$i" -gt 200 ] && fail "no refusal logged for mallory before the scan: $(cat "$tmp/d.err")"
	sleep 0.05
done
# a scan: 40 unknown keys, one handshake each, all refused; the log keeps to 5 lines per 10 s
$PY - "$ep" "$tmp/server.pub" <<'PYEOF' || fail "scan"
import sys, time, zmq
server = [l.split()[0] for l in open(sys.argv[2]) if not l.startswith("#")][0].encode()
ctx = zmq.Context()
socks = []
for _ in range(40):
    s = ctx.socket(zmq.SUB)
    s.curve_serverkey = server
    s.curve_publickey, s.curve_secretkey = zmq.curve_keypair()
    s.setsockopt(zmq.SUBSCRIBE, b"")
    s.setsockopt(zmq.LINGER, 0)
    s.connect(sys.argv[1])
    socks.append(s)
time.sleep(0.5)
got = sum(1 for s in socks if s.poll(10))
for s in socks:
    s.close()
sys.exit(1 if got else 0)
PYEOF
[ -s "$tmp/bob1.jsonl" ] && fail "bob received before being allowed"
{ cat "$tmp/allowed"; grep -v '^#' "$tmp/bob.pub"; } >"$tmp/allowed.new"
chmod 644 "$tmp/allowed.new"
mv "$tmp/allowed.new" "$tmp/allowed"
kill -HUP "$dpid"
# a bad list on the next SIGHUP is refused, the running one stays
i=0
while ! grep -q "CURVE: 2 allowed client keys" "$tmp/d.err"; do
	i=$((i + 1))
	[ "$i" -gt 100 ] && fail "no reload: $(cat "$tmp/d.err")"
	sleep 0.05
done
gw_collect_start "$tmp/bob.jsonl" --timeout 20 --until-final \
	--server-key "$tmp/server.pub" --client-key "$tmp/bob.key"
bpid=$gw_collect_pid
cp "$tmp/allowed" "$tmp/allowed.good"
echo "not-a-key" >"$tmp/allowed.new"
chmod 644 "$tmp/allowed.new"
mv "$tmp/allowed.new" "$tmp/allowed"
kill -HUP "$dpid"
# and a new key pair on the same endpoint asks for a restart
i=0
while ! grep -q "reload refused" "$tmp/d.err"; do
	i=$((i + 1))
	[ "$i" -gt 100 ] && fail "no refused reload: $(cat "$tmp/d.err")"
	sleep 0.05
done
mv "$tmp/allowed.good" "$tmp/allowed"
conf_set "$tmp/g.conf" publish curve_secret_key_file "$tmp/bob.key"
kill -HUP "$dpid"

gw_daemon_wait || fail "gearwatchd exit $?: $(cat "$tmp/d.err")"
end=$(date +%s.%N)
wait "$apid" || fail "alice's collector failed"
wait "$bpid" || fail "bob's collector failed"
wait "$spid" || fail "gearwatch subscribe with keys: $(cat "$tmp/sub.err")"
# the daemon is gone: what the refused clients got, they got by now
kill "$mpid" "$ppid" "$b1pid" 2>/dev/null || true
wait "$mpid" "$ppid" "$b1pid" || true
# the refused `gearwatch subscribe` says why, at once, instead of waiting in silence
wait "$mspid" && fail "subscribe with an unknown key: exit 0"
grep -q "refused this client's key (ZAP status 400): the daemon's \[publish\] curve_allowed_clients must list it" \
	"$tmp/msub.err" || fail "subscribe with an unknown key: $(cat "$tmp/msub.err")"
wait "$pspid" && fail "plaintext subscribe: exit 0"
# (on a loaded machine the daemon may close before the client read its greeting: then the
# failure is EPIPE, and the message says what to try)
grep -Eq "the daemon publishes encrypted \(CURVE\): connect with --server-key and --client-key|if the daemon publishes encrypted \(CURVE\), connect with --server-key and --client-key" \
	"$tmp/psub.err" || fail "plaintext subscribe: $(cat "$tmp/psub.err")"
[ -s "$tmp/msub.out" ] || [ -s "$tmp/psub.out" ] && fail "a refused subscribe printed messages"

grep -q '"topic": "features.testrig"' "$tmp/alice.jsonl" || fail "alice: no features"
grep -q '"final": true' "$tmp/alice.jsonl" || fail "alice: no final status"
grep -q '"topic": "status.testrig"' "$tmp/bob.jsonl" || fail "bob: nothing after the reload"
grep -q "^features.testrig #.* rpm=890.0" "$tmp/sub.out" || fail "subscribe: $(cat "$tmp/sub.out")"
[ -s "$tmp/mallory.jsonl" ] && fail "the unknown key received: $(head -c 300 "$tmp/mallory.jsonl")"
[ -s "$tmp/plain.jsonl" ] && fail "the plaintext client received: $(head -c 300 "$tmp/plain.jsonl")"

i=0
until tm capture-pane -p -t gw | grep -q "TOP-EXIT="; do
	i=$((i + 1))
	[ "$i" -gt 50 ] && fail "top with an unknown key did not exit: $(tm capture-pane -p -t gw)"
	sleep 0.1
done
tm capture-pane -J -p -t gw >"$tmp/top.screen"
grep -q "TOP-EXIT=1" "$tmp/top.screen" || fail "top: $(cat "$tmp/top.screen")"
grep -q "gearwatch top: .* refused this client's key (ZAP status 400)" "$tmp/top.screen" ||
	fail "top's message: $(cat "$tmp/top.screen")"

# 4. the counters and the log
refused=$($PY -c '
import json, sys
last = [json.loads(l)["msg"] for l in open(sys.argv[1]) if "status." in l][-1]
p = last["publish"]
print(p["auth_refused"], p["auth_allowed"], p["curve"], last["reload"]["done"],
      last["reload"]["refused"])' "$tmp/alice.jsonl")
set -- $refused
[ "$1" -ge 1 ] || fail "auth_refused $1"
[ "$1" -ge 44 ] || fail "auth_refused $1 (mallory 3 times, bob before the reload, the scan's 40)"
[ "$2" -ge 3 ] || fail "auth_allowed $2 (alice twice, bob)"
[ "$3" = True ] || fail "status publish.curve $3"
[ "$4" = 1 ] && [ "$5" = 2 ] || fail "reloads done $4, refused $5 (1 and 2 expected)"
grep -q "reload refused, the running configuration stays: $tmp/allowed:1: 'not-a-key' has 9 characters" \
	"$tmp/d.err" || fail "bad list on SIGHUP: $(cat "$tmp/d.err")"
grep -q "reload refused, the running configuration stays: \[publish\]: CURVE with a new key pair on the same endpoint needs a restart" \
	"$tmp/d.err" || fail "new key pair on SIGHUP: $(cat "$tmp/d.err")"
grep -F "CURVE client $mkey refused from " "$tmp/d.err" | grep -qF "unknown client key, not in $tmp/allowed" \
	|| fail "no refusal logged for mallory: $(cat "$tmp/d.err")"
grep -q "CURVE client bob (.*) admitted" "$tmp/d.err" || fail "bob's admission not logged"
grep -q "CURVE: 2 allowed client keys from $tmp/allowed" "$tmp/d.err" || fail "reload: $(cat "$tmp/d.err")"
logged=$(grep -c "refused from" "$tmp/d.err")
# the daemon ran less than 10 s: one window of the log limit
[ "$logged" -eq 5 ] || fail "$logged refusal lines for $1 refusals (5 expected)"

printf 'CURVE: %s handshakes refused, %s admitted, %s refusal lines logged, %.1f s daemon run\n' \
	"$1" "$2" "$logged" "$(awk "BEGIN { print $end - $start }")"
echo "daemon CURVE: OK"
