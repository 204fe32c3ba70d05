#!/bin/sh
# gearwatch ctl against a control socket that behaves as a loaded gearwatchd does: "busy"
# at accept, closed before the request is read. ctl must ask again (at most ten times),
# survive writing its request into the closed socket (strace delays that write until the
# daemon side has closed: once, this killed ctl with SIGPIPE during fault_flood), and say
# plainly when the daemon hangs up without an answer.
. tests/integration/lib/common.sh

command -v strace >/dev/null || fail "strace is not installed (Debian package strace)"

# serve MODE N: the stand-in on $tmp/c.sock, its count of connections into $tmp/served
serve() {
	rm -f "$tmp/c.sock" "$tmp/c.sock.ready" "$tmp/served"
	$PY "$LIB/fake_control.py" "$tmp/c.sock" "$1" "$2" >"$tmp/served" &
	pids="$pids $!"
	srv=$!
	wait_file "$tmp/c.sock.ready" 10
}
# slow CMD...: CMD with each write or send delayed 0.1 s, after the other side has closed
# (LeakSanitizer cannot run under ptrace: the sanitizer build leaves leaks to the others)
slow() {
	ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" strace -qq -o /dev/null -e trace=write,sendto -e inject=write,sendto:delay_enter=100000 "$@"
}
# ran STATUS: the last ctl exited STATUS; the stand-in saw the connections it expected
ran() {
	[ "$st" -eq "$1" ] || fail "$what: exit $st, expected $1: $(cat "$tmp/err")"
	wait "$srv" || fail "$what: the stand-in failed"
}

what="busy twice, then an answer, request written after the close"
serve busy2 3
st=0
slow "$GW" ctl -S "$tmp/c.sock" status >"$tmp/out" 2>"$tmp/err" || st=$?
ran 0
[ "$(cat "$tmp/out")" = '{"ok":true,"request":"status"}' ] || fail "$what: printed $(cat "$tmp/out")"
[ "$(cat "$tmp/served")" = 3 ] || fail "$what: $(cat "$tmp/served") connections"

what="busy twice, then an answer, at full speed"
serve busy2 3
st=0
"$GW" ctl -S "$tmp/c.sock" learn-baseline 12 >"$tmp/out" 2>"$tmp/err" || st=$?
ran 0
[ "$(cat "$tmp/out")" = '{"ok":true,"request":"learn-baseline 12"}' ] ||
	fail "$what: printed $(cat "$tmp/out")"

what="busy every time"
serve busy 10
st=0
slow "$GW" ctl -S "$tmp/c.sock" ack >"$tmp/out" 2>"$tmp/err" || st=$?
ran 1
grep -q '"error":"busy: 8 requests' "$tmp/out" || fail "$what: printed $(cat "$tmp/out")"
[ "$(cat "$tmp/served")" = 10 ] || fail "$what: asked $(cat "$tmp/served") times, expected 10"

what="hang-up without an answer"
serve hangup 1
st=0
slow "$GW" ctl -S "$tmp/c.sock" status >"$tmp/out" 2>"$tmp/err" || st=$?
ran 3
[ "$(cat "$tmp/err")" = "gearwatch ctl: $tmp/c.sock: gearwatchd closed the connection without an answer" ] ||
	fail "$what: said $(cat "$tmp/err")"
[ ! -s "$tmp/out" ] || fail "$what: printed $(cat "$tmp/out")"
echo "ctl: asks again when busy (3 and 10 connections), survives a closed socket, says a hang-up"
