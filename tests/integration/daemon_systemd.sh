# The shipped unit under a real systemd: a container (systemd-nspawn, the host's /usr,
# a volatile root) boots with a probe unit that starts gearwatchd.service as `make install`
# writes it, with a subscriber on its port, and reports what the daemon got: a dynamic user,
# READY=1 (Type=notify), its STATUS= line, the watchdog kept fed (a drop-in lowers WatchdogSec
# to 2 s for a 6 s paced replay: a missed ping would end it with Result=watchdog), the
# descriptor limit, its threads, a reload, the state directory, the control socket, and its
# lines in the journal; then a start with no subscriber, waiting longer than the watchdog.
# Needs root and systemd-nspawn (systemd-container).
. tests/integration/lib/common.sh
. tests/integration/lib/nspawn.sh

nspawn_require
nspawn_prepare
$PY "$LIB/gen_recording.py" "$gw/rec.wav" --seconds 6 --fault spall >/dev/null
port=$(free_tcp_port)
cat >"$gw/etc/gearwatch/gearwatch.conf" <<EOF
[source]
type = replay
path = /opt/gw/rec.wav
realtime = true
[analysis]
block_carrier_revs = 8
[publish]
endpoint = tcp://127.0.0.1:$port
wait_for_subscriber = 10
EOF
nspawn_unit gearwatchd
mkdir -p "$units/gearwatchd.service.d"
printf '[Service]\nWatchdogSec=2s\n' >"$units/gearwatchd.service.d/watchdog.conf"
cat >"$gw/probe.sh" <<EOF
#!/bin/sh
# inside the container: everything it reports is a "key value" line
set -u
/opt/gw/bin/gearwatch subscribe tcp://127.0.0.1:$port --json --until-final --timeout 40 \\
	>/opt/out/sub.jsonl 2>/opt/out/sub.err &
sub=\$!
sleep 0.5
systemctl start gearwatchd.service
echo "start_rc \$?"
pid=\$(systemctl show -p MainPID --value gearwatchd.service)
# (no awk: /usr/bin/awk is a link through /etc/alternatives, which a volatile /etc lacks)
echo "uid \$(sed -n 's/^Uid:[[:space:]]*\([0-9]*\).*/\1/p' /proc/\$pid/status)"
echo "nofile \$(sed -n 's/^Max open files *\([0-9]*\).*/\1/p' /proc/\$pid/limits)"
echo "threads \$(cat /proc/\$pid/task/*/comm | sort | tr '\\n' ' ')"
echo "watchdog_usec \$(systemctl show -p WatchdogUSec --value gearwatchd.service)"
sleep 1
echo "status_text \$(systemctl show -p StatusText --value gearwatchd.service)"
systemctl reload gearwatchd.service
echo "reload_rc \$?"
/opt/gw/bin/gearwatch ctl --socket /var/lib/gearwatch/control.sock status >/opt/out/ctl.json
echo "ctl_rc \$?"
wait \$sub
echo "sub_rc \$?"
n=0
while [ "\$(systemctl show -p ActiveState --value gearwatchd.service)" != inactive ] && [ \$n -lt 100 ]; do
	sleep 0.1
	n=\$((n + 1))
done
echo "result \$(systemctl show -p Result --value gearwatchd.service)"
echo "exit_status \$(systemctl show -p ExecMainStatus --value gearwatchd.service)"
echo "restarts \$(systemctl show -p NRestarts --value gearwatchd.service)"
echo "events \$(wc -l </var/lib/gearwatch/events.jsonl)"
echo "state_dir \$(stat -c '%a %U' /var/lib/private/gearwatch)"
# again with nobody subscribing: it waits (wait_for_subscriber, 10 s) longer than the
# watchdog's 2 s and must keep feeding it while it waits
systemctl start gearwatchd.service
sleep 4.5
echo "waiting_state \$(systemctl show -p ActiveState --value gearwatchd.service) \$(systemctl show -p NRestarts --value gearwatchd.service)"
systemctl stop gearwatchd.service
echo "waiting_result \$(systemctl show -p Result --value gearwatchd.service)"
journalctl -u gearwatchd.service -o cat --no-pager >/opt/out/journal.txt
echo "done"
EOF
nspawn_boot 90 gearwatchd
$PY - "$tmp/out" <<'PYEOF'
import json, os, sys
sys.path.insert(0, "tests/integration/lib")
from probe import Probe
d = sys.argv[1]
p = Probe(d, tail=2000)
got, journal, want = p.got, p.journal, p.want
want(got["start_rc"] == "0", "systemctl start (READY=1 of Type=notify)")
want(got["uid"] not in ("", "0"), "a dynamic user, not root")
want(got["nofile"] == "4096", "LimitNOFILE of the unit")
want("gw-publish" in got["threads"].split(), "the publisher thread")
want(got["watchdog_usec"] == "2s", "the watchdog drop-in")
want(got["status_text"].split(":")[0] in ("waiting", "running") and
     "rpm" in got["status_text"], "sd_notify STATUS=")
want(got["reload_rc"] == "0", "systemctl reload")
want(got["ctl_rc"] == "0", "gearwatch ctl status as root")
want(got["sub_rc"] == "0", "the subscriber got the final status")
want(got["result"] == "success" and got["exit_status"] == "0", "ended by the end of input, "
     "the watchdog fed")
want(got["restarts"] == "0", "no restart")
want(got["waiting_state"] == "active 0" and got["waiting_result"] == "success",
     "waiting for a subscriber longer than WatchdogSec, the watchdog fed")
want("Watchdog timeout" not in journal, "no watchdog timeout in the journal")
want(int(got["events"]) >= 2, "the event log in the state directory")
want(got["state_dir"].split()[0] == "750", "StateDirectoryMode")
want("replay source" in journal and "stopped (end of input)" in journal, "the journal")
want("reload" in journal.lower(), "the reload in the journal")
want("running as root" not in journal, "no root warning")
msgs = [json.loads(l) for l in open(os.path.join(d, "sub.jsonl"))]
final = msgs[-1]
want(final.get("final") and final["source"]["lost_frames"] == 0, "the final status")
ctl = json.load(open(os.path.join(d, "ctl.json")))
want(ctl["ok"], "ctl status")
print("under systemd: uid %s, %s descriptors, threads %s, watchdog 2 s fed, %s; %d messages, "
      "%s event-log lines" % (got["uid"], got["nofile"], got["threads"].strip(),
                              got["status_text"][:40], len(msgs), got["events"]))
PYEOF
