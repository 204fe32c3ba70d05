#!/bin/sh
# gearwatch bridge over TLS with a password: a test CA and a broker certificate made here by
# openssl, mosquitto with a TLS listener that refuses anonymous clients. The right password
# and CA deliver the replay's levels (read back by a TLS subscriber); a wrong password is
# refused with a message that names the user and the password file; a CA that did not sign
# the broker's certificate is refused as a TLS failure; neither is retried in a tight loop.
. tests/integration/lib/common.sh
. tests/integration/lib/bridge.sh

command -v openssl >/dev/null || fail "openssl missing"
pki=$tmp/pki
mkdir -p "$pki"
(
	cd "$pki"
	openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.crt -days 2 \
		-subj "/CN=gearwatch test CA" 2>/dev/null
	openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr \
		-subj "/CN=localhost" 2>/dev/null
	printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' >san.ext
	openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial \
		-out server.crt -days 2 -extfile san.ext 2>/dev/null
	openssl req -x509 -newkey rsa:2048 -nodes -keyout other.key -out other.crt -days 2 \
		-subj "/CN=another CA" 2>/dev/null
) || fail "openssl could not make the test PKI"
mosquitto_passwd -b -c "$pki/passwd" gw right-secret >/dev/null 2>&1 ||
	fail "mosquitto_passwd failed"
port=$(free_tcp_port)
mkdir -p "$tmp/mosq"
cat >"$tmp/mosq.conf" <<EOF
user root
log_dest file $tmp/mosq/mosquitto.log
listener $port 127.0.0.1
cafile $pki/ca.crt
certfile $pki/server.crt
keyfile $pki/server.key
allow_anonymous false
password_file $pki/passwd
EOF
mosq_start "$tmp/mosq.conf" "$port"
printf 'right-secret\n' >"$pki/right.pw"
printf 'wrong-secret\n' >"$pki/wrong.pw"
chmod 600 "$pki/right.pw" "$pki/wrong.pw"

$PY "$LIB/gen_recording.py" "$tmp/r.wav" --seconds 6 --fault spall >/dev/null
# bconf NAME PASSWORD_FILE CA_FILE: a configuration for one bridge
bconf() {
	replay_conf "$tmp/$1.conf" "$tmp/r.wav"
	conf_set "$tmp/$1.conf" publish endpoint "ipc://$tmp/$1.sock"
	conf_set "$tmp/$1.conf" state directory "$tmp/state-$1"
	cat >>"$tmp/$1.conf" <<EOF
[mqtt]
host = localhost
port = $port
site = plant1
client_id = $1
username = gw
password_file = $2
ca_file = $3
[bridge]
state_directory = $tmp/bridge-$1
EOF
}

# the right credentials: the replay reaches a TLS subscriber
bconf good "$pki/right.pw" "$pki/ca.crt"
$PY "$LIB/mqtt_sub.py" localhost "$port" "$tmp/sub.jsonl" --topic 'gearwatch/plant1/testrig/levels' \
	--cafile "$pki/ca.crt" --username gw --password right-secret --ready "$tmp/sub.ready" \
	--stop "$tmp/sub.stop" --timeout 40 &
sub_pid=$!
pids="$pids $sub_pid"
wait_file "$tmp/sub.ready" 10
bridge_start -l "$tmp/good.err" "$tmp/good.conf"
gw_daemon_run -t 30 -l "$tmp/d.err" "$tmp/good.conf" || fail "gearwatchd: $(tail -n 5 "$tmp/d.err")"
bridge_log=$tmp/good.err
bridge_wait_drained "$tmp/bridge-good" mqtt levels 5 15
sleep 0.3
touch "$tmp/sub.stop"
wait "$sub_pid" || fail "the TLS subscriber failed"
kill -TERM "$bridge_pid"
wait "$bridge_pid" || fail "the bridge's exit status: $?"
n=$(wc -l <"$tmp/sub.jsonl")
[ "$n" -ge 5 ] || fail "only $n levels over TLS: $(cat "$tmp/good.err")"
grep -q "connected to the broker localhost:$port (MQTT 5)" "$tmp/good.err" ||
	fail "the TLS bridge's log: $(cat "$tmp/good.err")"

# a wrong password: refused, and said so
bconf wrong "$pki/wrong.pw" "$pki/ca.crt"
bridge_start -l "$tmp/wrong.err" "$tmp/wrong.conf"
i=0
until grep -q "refused" "$tmp/wrong.err"; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "no refusal from the bridge with a wrong password: $(cat "$tmp/wrong.err")"
	sleep 0.1
done
sleep 3
kill -TERM "$bridge_pid"
wait "$bridge_pid" || true
want="gearwatch bridge: broker localhost:$port refused the connection: Not authorized (username 'gw', password from $pki/wrong.pw); check [mqtt] username and password_file"
grep -qxF "$want" "$tmp/wrong.err" || fail "the refusal: $(cat "$tmp/wrong.err"), expected $want"
[ "$(grep -c refused "$tmp/wrong.err")" -eq 1 ] || fail "the refusal logged at every attempt: $(cat "$tmp/wrong.err")"
attempts=$(grep -c "gw' failed, not authorised\|not authorised" "$tmp/mosq/mosquitto.log" || true)
[ "$attempts" -le 4 ] || fail "$attempts attempts in 3 s: no backoff"

# a CA that did not sign the broker's certificate
bconf other "$pki/right.pw" "$pki/other.crt"
bridge_start -l "$tmp/other.err" "$tmp/other.conf"
i=0
until grep -q "broker localhost:$port" "$tmp/other.err"; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "no TLS failure reported: $(cat "$tmp/other.err")"
	sleep 0.1
done
kill -TERM "$bridge_pid"
wait "$bridge_pid" || true
grep -q "TLS" "$tmp/other.err" || fail "the TLS failure: $(cat "$tmp/other.err")"
echo "TLS with a test CA: $n levels delivered; a wrong password refused ($(grep refused "$tmp/wrong.err" | cut -c1-60)...), once, with backoff; a foreign CA: $(grep "broker localhost" "$tmp/other.err" | head -n 1)"
