# Shared by the bridge tests (after common.sh): a real mosquitto broker and a real PostgreSQL
# server on loopback, in $tmp, and gearwatch bridge itself.

# mosq_conf FILE PORT [extra lines...]: a broker on 127.0.0.1:PORT, anonymous, persistent
# (its sessions and retained messages survive a restart), state in $tmp/mosq. `user root`:
# started as root it would otherwise become the user mosquitto, who cannot read $tmp.
mosq_conf() {
	_f=$1
	_p=$2
	shift 2
	mkdir -p "$tmp/mosq"
	cat >"$_f" <<EOF
user root
persistence true
persistence_location $tmp/mosq/
autosave_interval 1
log_dest file $tmp/mosq/mosquitto.log
log_type all
listener $_p 127.0.0.1
allow_anonymous true
EOF
	for _l in "$@"; do echo "$_l" >>"$_f"; done
}

# mosq_start CONF PORT: the broker, running and listening when it returns; sets mosq_pid.
mosq_start() {
	command -v mosquitto >/dev/null || [ -x /usr/sbin/mosquitto ] ||
		fail "mosquitto missing (tools/install-deps installs it)"
	/usr/sbin/mosquitto -c "$1" >>"$tmp/mosq/stdout" 2>&1 &
	mosq_pid=$!
	pids="$pids $mosq_pid"
	_n=0
	until $PY -c "import socket,sys; socket.create_connection(('127.0.0.1', $2), 0.2)" 2>/dev/null; do
		_n=$((_n + 1))
		[ $_n -gt 100 ] && fail "mosquitto did not listen on $2: $(tail -n 5 "$tmp/mosq/mosquitto.log")"
		gw_running "$mosq_pid" || fail "mosquitto ended: $(tail -n 5 "$tmp/mosq/mosquitto.log" "$tmp/mosq/stdout")"
		sleep 0.05
	done
}

# mosq_stop: SIGTERM and wait (mosquitto saves its persistence file as it ends).
mosq_stop() {
	kill -TERM "$mosq_pid" 2>/dev/null || true
	wait "$mosq_pid" 2>/dev/null || true
}

# bridge_start [-l LOG] CONF [ARGS...]: gearwatch bridge in the background; sets bridge_pid.
bridge_start() {
	bridge_log=$tmp/bridge.err
	if [ "$1" = -l ]; then
		bridge_log=$2
		shift 2
	fi
	"$GW" bridge --config "$@" 2>>"$bridge_log" &
	bridge_pid=$!
	pids="$pids $bridge_pid"
}

# bridge_status DIR KEY...: a value of DIR/status.json, e.g. bridge_status d mqtt spooled
bridge_status() {
	_d=$1
	shift
	$PY - "$_d/status.json" "$@" <<'PYEOF'
import json, sys
try:
    v = json.load(open(sys.argv[1]))
except (OSError, ValueError):
    print("")
    sys.exit(0)
for k in sys.argv[2:]:
    v = v.get(k, {}) if isinstance(v, dict) else {}
print(json.dumps(v) if isinstance(v, (dict, list, bool)) else v)
PYEOF
}

# bridge_wait_drained DIR SINK KIND COUNT SECONDS: until DIR/status.json says the bridge
# received at least COUNT messages of KIND (levels, alarm, ...) and SINK (mqtt, postgres) has
# nothing left in the spool.
bridge_wait_drained() {
	_n=0
	while :; do
		_r=$($PY -c "import json,sys; s=json.load(open('$1/status.json')); print(s['received']['$3'], s['$2']['spooled'])" 2>/dev/null || echo "0 1")
		_got=${_r% *}
		_left=${_r#* }
		[ "$_got" -ge "$4" ] && [ "$_left" -eq 0 ] && return 0
		_n=$((_n + 1))
		[ $_n -gt $(($5 * 10)) ] && fail "the bridge did not deliver: $_got of $4 $3 messages received, $_left left in its spool for $2: $(tail -n 10 "$bridge_log")"
		sleep 0.1
	done
}

# pg_start DIR PORT: a fresh PostgreSQL 15 cluster in DIR (initdb as the user postgres, trust
# authentication, a unix socket in DIR only), running when it returns; pg_conninfo is set.
PG_BIN=/usr/lib/postgresql/15/bin
pg_start() {
	[ -x $PG_BIN/initdb ] || fail "PostgreSQL 15 missing (tools/install-deps installs postgresql-15)"
	id postgres >/dev/null 2>&1 || fail "no user postgres (the postgresql-15 package makes it)"
	if [ ! -e "$1/PG_VERSION" ]; then
		mkdir -p "$1"
		chown postgres "$1"
		chmod 700 "$1"
		# the server's user must reach the socket directory through $tmp
		chmod 755 "$tmp"
		runuser -u postgres -- $PG_BIN/initdb -D "$1" -A trust -U postgres --no-sync >"$tmp/initdb.log" 2>&1 ||
			fail "initdb: $(tail -n 5 "$tmp/initdb.log")"
	fi
	runuser -u postgres -- $PG_BIN/pg_ctl -D "$1" -l "$1/server.log" -w -t 20 \
		-o "-k $1 -c listen_addresses='' -p $2 -c fsync=off" start >/dev/null ||
		fail "pg_ctl start: $(tail -n 5 "$1/server.log")"
	pg_conninfo="host=$1 port=$2 dbname=postgres user=postgres"
	pg_dir=$1
}

pg_stop() {
	runuser -u postgres -- $PG_BIN/pg_ctl -D "$1" -m fast -w stop >/dev/null 2>&1 || true
}

# psql_q SQL: one value
psql_q() {
	runuser -u postgres -- /usr/lib/postgresql/15/bin/psql -h "$pg_dir" -p "$pg_port" -U postgres \
		-d postgres -At -c "$1"
}

# the PostgreSQL server is no child of the test: stopped at exit too
pg_dir=
cleanup() {
	[ -z "$pg_dir" ] || pg_stop "$pg_dir"
	for p in $pids; do kill "$p" 2>/dev/null || true; done
	rm -rf "$tmp"
}
