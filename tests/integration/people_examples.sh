#!/bin/sh
# The example dashboard clients of tools/examples/ against a real gearwatchd: a spalled-planet
# replay must reach each of them as a "danger (was ok)" alarm naming the kurtosis rule, in
# plaintext and with CURVE keys (options for Python, environment variables for Node).
# The Node.js client needs the zeromq npm package: installed once into $GW_BUILD/node-examples
# from the npm registry (tools/examples/node/install); skipped with a message only when npm
# or the registry is not available here.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/spall.wav" --seconds 12 --fault spall

# run_client NAME CMD...: the client subscribes first (the daemon waits for a subscriber),
# then the replay runs to its end; the client's output lands in $tmp/NAME.out
run_client() {
	name=$1
	shift
	replay_conf "$tmp/$name.conf" "$tmp/spall.wav"
	case $name in *-curve)
		conf_set "$tmp/$name.conf" publish curve_secret_key_file "$tmp/server.key"
		conf_set "$tmp/$name.conf" publish curve_allowed_clients "$tmp/allowed"
		;;
	esac
	"$@" "ipc://$tmp/pub.sock" --changes --count 1 --timeout 30 >"$tmp/$name.out" 2>"$tmp/$name.err" &
	cpid=$!
	pids="$pids $cpid"
	# the client has no ready file: the daemon's wait_for_subscriber covers the join
	gw_daemon_run -l "$tmp/$name.daemon" "$tmp/$name.conf" ||
		fail "$name: gearwatchd exit $?: $(cat "$tmp/$name.daemon")"
	wait "$cpid" || fail "$name: client failed: $(cat "$tmp/$name.err")"
	rm -rf "$tmp/state"
	grep -q "testrig danger (was ok) ring_a.kurtosis=" "$tmp/$name.out" ||
		fail "$name printed: $(cat "$tmp/$name.out")"
	grep -q "\[alert 4, danger 6\]" "$tmp/$name.out" || fail "$name: thresholds missing"
	echo "$name: $(cat "$tmp/$name.out")"
}

run_client python $PY tools/examples/python/alarms.py
# encrypted (docs/user-guide.md, Encrypted publishing): the same with the keys of gearwatch keygen
"$GW" keygen "$tmp/server" >/dev/null && "$GW" keygen "$tmp/client" >/dev/null || fail "keygen"
grep -v '^#' "$tmp/client.pub" >"$tmp/allowed"
run_client python-curve $PY tools/examples/python/alarms.py --server-key "$tmp/server.pub" \
	--client-key "$tmp/client.key"

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
	echo "SKIP node example: node/npm not installed (Debian: nodejs, npm)"
	exit 0
fi
nm="$build/node-examples"
if [ ! -d "$nm/node_modules/zeromq" ] ||
	! (cd "$nm" && node -e 'require("zeromq")') 2>/dev/null; then
	if ! timeout 120 tools/examples/node/install "$nm" >"$tmp/npm.log" 2>&1; then
		echo "SKIP node example: the zeromq npm package could not be installed here:"
		sed 's/^/  | /' "$tmp/npm.log" | tail -n 15
		exit 0
	fi
fi
run_client node env NODE_PATH="$nm/node_modules" node tools/examples/node/alarms.js
# and with CURVE keys from the environment
run_client node-curve env NODE_PATH="$nm/node_modules" GEARWATCH_SERVER_KEY="$tmp/server.pub" \
	GEARWATCH_CLIENT_KEY="$tmp/client.key" node tools/examples/node/alarms.js
echo "examples: OK"
