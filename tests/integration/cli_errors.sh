#!/bin/sh
# Every gearwatch command given an input file it cannot read (missing, a directory, no read
# permission) says so in plain words, naming the file, and exits 1: recordings, CSV speed
# profiles, event logs, baselines, signatures, key files, and the configuration (whose
# loader's own message is the daemon's too). A wrong command line still exits 2.
. tests/integration/lib/common.sh

command -v setpriv >/dev/null || fail "setpriv is not installed (Debian package util-linux)"
command -v script >/dev/null || fail "script is not installed (Debian package bsdutils)"
# root reads anything: the unreadable cases run as nobody (the others too, for one setup)
chmod 755 "$tmp"
if [ "$(id -u)" -eq 0 ]; then
	as_other() { setpriv --reuid=65534 --regid=65534 --clear-groups "$@"; }
else
	as_other() { "$@"; }
fi

"$GW" simulate --profile steady:890 --rate 8000 --duration 0.5 -o "$tmp/ok.wav" 2>/dev/null ||
	fail "simulate for the readable recording"
"$GW" keygen "$tmp/k" >/dev/null || fail "keygen"
chmod 644 "$tmp/ok.wav" "$tmp/ok.json" "$tmp/k.pub"
for ext in wav csv jsonl json pub key conf; do
	mkdir "$tmp/dir.$ext"
	echo x > "$tmp/locked.$ext"
	chmod 000 "$tmp/locked.$ext"
done
# the premise: the test user really cannot read the locked files, yet can run the binary
as_other cat "$tmp/locked.wav" >/dev/null 2>&1 && fail "locked.wav is readable: no case to test"
as_other "$GW" --version >/dev/null || fail "the test user cannot run $GW"

cases=0
# check STATUS MESSAGE CMD...: stderr is exactly MESSAGE (one line), the exit status STATUS
check() {
	want_st=$1 want=$2
	shift 2
	cases=$((cases + 1))
	st=0
	as_other timeout 20 "$@" >"$tmp/out" 2>"$tmp/err" </dev/null || st=$?
	[ "$st" -eq "$want_st" ] || fail "'$*': exit $st, expected $want_st: $(cat "$tmp/err")"
	[ "$(cat "$tmp/err")" = "$want" ] ||
		fail "'$*': stderr is '$(cat "$tmp/err")', expected '$want'"
}
# check_tty STATUS MESSAGE CMD...: the same for a command that needs a terminal (top), whose
# stderr is then the terminal's output
check_tty() {
	want_st=$1 want=$2
	shift 2
	cases=$((cases + 1))
	st=0
	as_other timeout 20 script -qec "$*" /dev/null >"$tmp/out" 2>&1 </dev/null || st=$?
	[ "$st" -eq "$want_st" ] || fail "'$*' in a terminal: exit $st, expected $want_st: $(cat "$tmp/out")"
	[ "$(tr -d '\r' < "$tmp/out")" = "$want" ] ||
		fail "'$*' in a terminal: output '$(cat "$tmp/out")', expected '$want'"
}

sig=$(pwd)/etc/signatures.json
for kind in none dir locked; do
	case $kind in
	none) why="no such file" ;;
	dir) why="is a directory" ;;
	locked) why="permission denied" ;;
	esac
	# inputs the commands check before they open them
	f=$tmp/$kind.wav
	check 1 "gearwatch analyze: $f: $why" "$GW" analyze "$f"
	check 1 "gearwatch plot: $f: $why" "$GW" plot spectrum "$f" -o "$tmp/x.png"
	check 1 "gearwatch plot: $f: $why" "$GW" plot signal "$f" -o "$tmp/x.png"
	check 1 "gearwatch compare: $f: $why" "$GW" compare "$f" "$tmp/ok.wav"
	check 1 "gearwatch compare: $f: $why" "$GW" compare "$tmp/ok.wav" "$f"
	check 1 "gearwatch baseline: $f: $why" "$GW" baseline learn "$tmp/ok.wav" "$f" -o "$tmp/b.json"
	check 1 "gearwatch diagnose: $f: $why" "$GW" diagnose "$f" --signatures "$sig"
	f=$tmp/$kind.csv
	check 1 "gearwatch simulate: $f: $why" "$GW" simulate --profile "csv:$f" -o "$tmp/x.wav"
	check 1 "gearwatch plot: $f: $why" "$GW" plot tvms "$f" -o "$tmp/x.png"
	f=$tmp/$kind.jsonl
	check 1 "gearwatch plot: $f: $why" "$GW" plot trend "$f" -o "$tmp/x.png"
	f=$tmp/$kind.json
	check 1 "gearwatch diagnose: $f: $why" "$GW" diagnose "$tmp/ok.wav" --baseline "$f"
	check 1 "gearwatch diagnose: $f: $why" "$GW" diagnose "$tmp/ok.wav" --signatures "$f"
	check_tty 1 "gearwatch top: $f: $why" "$GW" top --baseline "$f" "ipc://$tmp/none.sock"
	f=$tmp/$kind.pub
	check 1 "gearwatch subscribe: $f: $why" "$GW" subscribe "ipc://$tmp/none.sock" \
		--server-key "$f" --client-key "$tmp/k.key"
	f=$tmp/$kind.key
	check 1 "gearwatch subscribe: $f: $why" "$GW" subscribe "ipc://$tmp/none.sock" \
		--server-key "$tmp/k.pub" --client-key "$f"
	check_tty 1 "gearwatch top: $f: $why" "$GW" top "ipc://$tmp/none.sock" \
		--server-key "$tmp/k.pub" --client-key "$f"

	# the configuration: its loader's message (common/io/config.c), the same as gearwatchd's
	f=$tmp/$kind.conf
	case $kind in
	none) msg="$f: cannot open: no such file" ;;
	dir) msg="$f: cannot open: is a directory" ;;
	locked) msg="$f: cannot open: permission denied" ;;
	esac
	check 1 "$msg" "$GW" kinematics --rpm 890 -c "$f"
	check 1 "$msg" "$GW" analyze "$tmp/ok.wav" -c "$f"
	check 1 "$msg" "$GW" subscribe -c "$f"
	check 1 "$msg" "$GW" signatures -o "$tmp/s.json" -c "$f"
	check 1 "$msg" "$GW" simulate --profile steady:890 -o "$tmp/x.wav" -c "$f"
	check 1 "$msg" "$GW" modes -c "$f"
	check 1 "$msg" "$GW" baseline learn "$tmp/ok.wav" -o "$tmp/b.json" -c "$f"
	check 1 "$msg" "$GW" diagnose "$tmp/ok.wav" -c "$f"
	check 1 "$msg" "$GW" ctl -c "$f" status
	check 1 "$msg" "$GW" plot spectrum "$tmp/ok.wav" -o "$tmp/x.png" -c "$f"
	check 1 "$msg" "$GW" compare "$tmp/ok.wav" "$tmp/ok.wav" -c "$f"
	check_tty 1 "$msg" "$GW" top -c "$f"
done

# a readable file that is no recording: libsndfile's reason, under the command's name
echo "not a recording" >"$tmp/text.wav"
chmod 644 "$tmp/text.wav"
check 1 "gearwatch plot: $tmp/text.wav: cannot read as a recording: Format not recognised." \
	"$GW" plot spectrum "$tmp/text.wav" -o "$tmp/x.png"
check 1 "gearwatch compare: $tmp/text.wav: cannot read as a recording: Format not recognised." \
	"$GW" compare "$tmp/text.wav" "$tmp/ok.wav"

# a wrong command line is a usage error (2), whatever the files
check 2 "gearwatch analyze: unexpected argument '$tmp/none.wav'
usage: gearwatch analyze FILE [options]; see gearwatch analyze --help" \
	"$GW" analyze "$tmp/ok.wav" "$tmp/none.wav"
check 2 "gearwatch subscribe: --client-key needs --server-key too (CURVE: the daemon's public key and this client's key pair)
usage: gearwatch subscribe [ENDPOINT] [options]; see gearwatch subscribe --help" \
	"$GW" subscribe "ipc://$tmp/none.sock" --client-key "$tmp/none.key"
# nothing written where an input was refused
[ ! -e "$tmp/x.png" ] && [ ! -e "$tmp/b.json" ] && [ ! -e "$tmp/s.json" ] && [ ! -e "$tmp/x.wav" ] ||
	fail "a refused input left an output: $(ls "$tmp")"
echo "$cases cases: missing, directory and unreadable inputs named, exit 1; usage exit 2: OK"
