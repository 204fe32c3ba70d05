# No file written outside the state directory and the ipc directory: gearwatchd runs under
# strace -f through a real-time replay that writes the event log, an event capture, a
# baseline learned through `gearwatch ctl learn-baseline`, an ack, a SIGHUP reload and a
# SIGTERM. Every open for writing, create, mkdir, rename, link, unlink, truncate and chmod
# it made must name a path under $tmp/state or $tmp/run (the ZeroMQ ipc:// socket); the
# trace must show the event log, the capture and the learned baseline being written.
. tests/integration/lib/common.sh
command -v strace >/dev/null || fail "strace is not installed (tools/debian-packages.txt)"

"$GW" simulate -p steady:2400 -d 12 -r 8192 -n 0.1 -s 7 -C spall --spall-severity 1 \
	-o "$tmp/spall.wav" >/dev/null 2>&1 || fail "simulate"
mkdir -p "$tmp/run"
replay_conf "$tmp/g.conf" "$tmp/spall.wav" "[signatures]" "path = $(pwd)/etc/signatures.json" \
	"[capture]" "enabled = true" "pre_s = 1" "post_s = 0.5"
conf_set "$tmp/g.conf" source realtime true
conf_set "$tmp/g.conf" publish wait_for_subscriber 0
conf_set "$tmp/g.conf" publish endpoint "ipc://$tmp/run/pub.sock"
# ThreadSanitizer's runtime (make tsan) creates and unlinks a scratch file in TMPDIR at start
[ -z "${GW_TSAN:-}" ] || export TMPDIR="$tmp/run"
# LeakSanitizer cannot run under ptrace (make sanitize): leaks are checked by the other tests
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" strace -f -qq -s 4096 -o "$tmp/trace" -e signal=none \
	-e trace=bind,open,openat,openat2,creat,mkdir,mkdirat,rename,renameat,renameat2,link,linkat,symlink,symlinkat,unlink,unlinkat,truncate,chmod,fchmodat,chown,lchown,fchownat,mknod,mknodat,utimensat \
	"$GWD" --config "$tmp/g.conf" 2>"$tmp/err" &
dpid=$!
pids="$pids $dpid"
wait_file "$tmp/state/control.sock" 20
gpid=$(cat "/proc/$dpid/task/$dpid/children") # gearwatchd, strace's child: signals go to it
[ -n "$gpid" ] || fail "no gearwatchd under strace"
i=0
until timeout 5 "$GW" ctl -c "$tmp/g.conf" ack >"$tmp/ack" 2>&1; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "no alarm to acknowledge after 10 s: $(cat "$tmp/ack")"
	sleep 0.1
done
# after the ack: a baseline learned live from 1 s of the spall (written, though its one bin
# has too few blocks to be learned: the spall is then not learned at this speed)
timeout 5 "$GW" ctl -c "$tmp/g.conf" learn-baseline 1 >"$tmp/learn" || fail "learn-baseline: $(cat "$tmp/learn")"
i=0
until timeout 5 "$GW" ctl -c "$tmp/g.conf" status | grep -q '"learned_baseline"'; do
	i=$((i + 1))
	[ $i -gt 100 ] && fail "no learned baseline after 10 s"
	sleep 0.1
done
sleep 0.6 # the capture's post-trigger half second
conf_set "$tmp/g.conf" daemon machine rig2
kill -HUP "$gpid"
sleep 0.5
kill -TERM "$gpid"
wait "$dpid" || fail "gearwatchd exit $?: $(cat "$tmp/err")"
grep -q "reloaded $tmp/g.conf" "$tmp/err" || fail "no reload: $(cat "$tmp/err")"

$PY - "$tmp" "$(pwd)" <<'PYEOF'
import os, re, sys
tmp, cwd = sys.argv[1], sys.argv[2]
allowed = [tmp + "/state", tmp + "/run"]
call = re.compile(r'^\d+ +(\w+)\((.*)\) += (-?\d+)')
strs = re.compile(r'"((?:[^"\\]|\\.)*)"')
writes = re.compile(r'O_WRONLY|O_RDWR|O_CREAT|O_TRUNC|O_APPEND')
bad, written = [], set()
for line in open(tmp + "/trace"):
    m = call.match(line)
    if not m or int(m.group(3)) < 0:
        continue                                  # unfinished, or it failed: nothing written
    name, args = m.group(1), m.group(2)
    if name.startswith("open") or name == "creat":
        if name != "creat" and not writes.search(args):
            continue
        paths = strs.findall(args)[:1]
    else:
        paths = strs.findall(args)
    for p in paths:
        p = os.path.normpath(p if p.startswith("/") else os.path.join(cwd, p))
        if not any(p == a or p.startswith(a + "/") for a in allowed):
            bad.append(line.strip())
        written.add(p)
assert not bad, "written outside the state and ipc directories:\n" + "\n".join(bad)
names = {os.path.basename(p) for p in written}
assert "events.jsonl" in names and "baseline-learned.json" in names, sorted(names)
assert [n for n in names if n.startswith("capture-") and n.endswith(".wav")], sorted(names)
print("files: %d paths written, all under state/ and run/: %s" % (len(written), ", ".join(sorted(names))))
PYEOF
