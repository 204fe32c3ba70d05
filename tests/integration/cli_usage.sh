#!/bin/sh
# The command line of gearwatch and gearwatchd: --version from the Makefile's VERSION, an
# unknown command or option answered with the nearest valid name and one usage line (not
# the whole help), the same for all 14 commands, and the exit statuses of gearwatch(1).
. tests/integration/lib/common.sh

# expect STATUS TEXT CMD...: stderr is exactly TEXT, the exit status STATUS
expect() {
	want_st=$1 want=$2
	shift 2
	st=0
	"$@" >"$tmp/out" 2>"$tmp/err" </dev/null || st=$?
	[ "$st" -eq "$want_st" ] || fail "'$*': exit $st, expected $want_st: $(cat "$tmp/err")"
	[ "$(cat "$tmp/err")" = "$want" ] || fail "'$*': stderr is
$(cat "$tmp/err")
expected
$want"
}

# --- --version: the Makefile's VERSION, on stdout, status 0
version=$(sed -n 's/^VERSION *:= *\([^ ]*\)$/\1/p' Makefile)
[ -n "$version" ] || fail "no 'VERSION := ...' line in the Makefile"
expect 0 "" "$GW" --version
[ "$(cat "$tmp/out")" = "gearwatch $version" ] || fail "gearwatch --version: $(cat "$tmp/out")"
expect 0 "" "$GWD" --version
[ "$(cat "$tmp/out")" = "gearwatchd $version" ] || fail "gearwatchd --version: $(cat "$tmp/out")"
expect 0 "" "$GWD" -V
[ "$(cat "$tmp/out")" = "gearwatchd $version" ] || fail "gearwatchd -V: $(cat "$tmp/out")"
"$GW" --help | grep -qx "       gearwatch --version" || fail "gearwatch --help lacks --version"
"$GWD" --help | grep -q "^  -V, --version " || fail "gearwatchd --help lacks --version"

# --- unknown commands: the nearest one when it is close, else the list
top_usage="usage: gearwatch COMMAND [options]; see gearwatch --help"
expect 2 "gearwatch: unknown command 'analyse'; did you mean 'analyze'?
$top_usage" "$GW" analyse
expect 2 "gearwatch: unknown command 'sub'; did you mean 'subscribe'?
$top_usage" "$GW" sub
expect 2 "gearwatch: unknown command 'tpo'; did you mean 'top'?
$top_usage" "$GW" tpo
expect 2 "gearwatch: unknown command 'frobnicate'; valid commands: kinematics analyze subscribe signatures simulate modes baseline diagnose ctl plot top keygen compare web history bridge (see gearwatch --help)" \
	"$GW" frobnicate
expect 2 "gearwatch: unknown option --versoin; did you mean --version?
$top_usage" "$GW" --versoin
expect 2 "gearwatch: unknown option -x
$top_usage" "$GW" -x

# --- unknown options, for every command of the table: its own options are offered
plot_usage="usage: gearwatch plot KIND INPUT -o OUT.png [options]; see gearwatch plot --help"
expect 2 "gearwatch plot: unknown option --sizee; did you mean --size?
$plot_usage" "$GW" plot --sizee 10x10
expect 2 "gearwatch plot: --fr is ambiguous: --frequency --from
$plot_usage" "$GW" plot spectrum x.wav --fr 1
expect 2 "gearwatch plot: --size needs a value
$plot_usage" "$GW" plot spectrum x.wav --size
# a range of orders, read by one parser for plot and compare
expect 2 "gearwatch plot: --orders expects LO:HI with 0 <= LO < HI, got '5:2'
$plot_usage" "$GW" plot spectrum x.wav -o x.png --orders 5:2
expect 2 "gearwatch compare: --orders expects LO:HI with 0 <= LO < HI, got '5'
usage: gearwatch compare MEASURED SIMULATED [options]; see gearwatch compare --help" \
	"$GW" compare x.wav y.wav --orders 5
expect 2 "gearwatch analyze: --json takes no value
usage: gearwatch analyze FILE [options]; see gearwatch analyze --help" "$GW" analyze x.wav --json=yes
expect 2 "gearwatch ctl: --socket needs a value
usage: gearwatch ctl [options] ack|status|learn-baseline [SECONDS]; see gearwatch ctl --help" \
	"$GW" ctl --sock
n=0
for cmd in $(sed -n 's/^[[:space:]]*{ *"\([a-z_-]*\)", *".*", *gw_cmd_[a-z_]* *},.*/\1/p' tools/gearwatch.c); do
	n=$((n + 1))
	"$GW" "$cmd" --help >"$tmp/help" || fail "gearwatch $cmd --help: exit $?"
	usage=$(head -n 1 "$tmp/help")
	case $usage in "usage: gearwatch $cmd"*) ;; *) fail "gearwatch $cmd --help starts '$usage'" ;; esac
	# the one-line usage of the errors: "usage: gearwatch CMD ...; see gearwatch CMD --help"
	action=""
	[ "$cmd" = baseline ] && action=learn
	"$GW" "$cmd" $action --no-such-option >/dev/null 2>"$tmp/err" && fail "$cmd accepted --no-such-option"
	[ "$(wc -l < "$tmp/err")" -eq 2 ] || fail "gearwatch $cmd --no-such-option: not two lines: $(cat "$tmp/err")"
	[ "$(head -n 1 "$tmp/err")" = "gearwatch $cmd: unknown option --no-such-option" ] ||
		fail "gearwatch $cmd: $(head -n 1 "$tmp/err")"
	line=$(tail -n 1 "$tmp/err")
	case $line in "usage: gearwatch $cmd "*"; see gearwatch $cmd --help") ;;
	*) fail "gearwatch $cmd: usage line '$line'" ;; esac
	# the longest option its --help lists with its last letter doubled: that one is offered
	opt=$(sed -n 's/^ *\(-[A-Za-z], \)\{0,1\}\(--[a-z][a-z-]*\).*/\2/p' "$tmp/help" |
		grep -vx -- '--help' | awk '{ print length, $0 }' | sort -rn | head -n 1 | cut -d' ' -f2)
	[ -n "$opt" ] || fail "gearwatch $cmd --help names no option"
	typo="$opt$(printf '%s' "$opt" | tail -c 1)"
	expect 2 "gearwatch $cmd: unknown option $typo; did you mean $opt?
$line" "$GW" "$cmd" $action "$typo"
done
[ "$n" -eq 16 ] || fail "$n commands in tools/gearwatch.c, 16 expected"

# --- gearwatchd the same
d_usage="usage: gearwatchd [--config FILE] [--check-config]; see gearwatchd --help"
expect 2 "gearwatchd: unknown option --confg; did you mean --config?
$d_usage" "$GWD" --confg x
expect 2 "gearwatchd: --c is ambiguous: --config --check-config
$d_usage" "$GWD" --c
expect 2 "gearwatchd: -c needs a value
$d_usage" "$GWD" -c
expect 2 "gearwatchd: unexpected argument 'extra'
$d_usage" "$GWD" extra

# --- the exit statuses of gearwatch(1): 0 done, 1 failed, 2 usage, 3 no daemon
expect 0 "" "$GW" kinematics --rpm 890
expect 1 "gearwatch analyze: $tmp/none.wav: no such file" "$GW" analyze "$tmp/none.wav"
expect 2 "gearwatch kinematics: --rpm is required
usage: gearwatch kinematics --rpm R [options]; see gearwatch kinematics --help" "$GW" kinematics
expect 3 "gearwatch ctl: $tmp/none.sock: No such file or directory (is gearwatchd running with this [state] directory?)" \
	"$GW" ctl --socket "$tmp/none.sock" status
expect 3 "gearwatch subscribe: no message from ipc://$tmp/none.sock within 0.3 s" \
	"$GW" subscribe "ipc://$tmp/none.sock" --timeout 0.3
# an endpoint libzmq refuses is a bad command line, for subscribe and top alike
expect 2 "gearwatch subscribe: cannot connect to 'bogus://x': Protocol not supported" \
	"$GW" subscribe bogus://x
st=0
script -qec "$GW top bogus://x" /dev/null >"$tmp/tty" </dev/null || st=$?
[ "$st" -eq 2 ] && [ "$(tr -d '\r' < "$tmp/tty")" = "gearwatch top: bogus://x: cannot connect: Protocol not supported" ] ||
	fail "top bogus://x: exit $st: $(cat "$tmp/tty")"
echo "version, suggestions, one-line usage for $n commands and gearwatchd, exit statuses: OK"
