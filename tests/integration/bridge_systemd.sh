#!/bin/sh
# The shipped gearwatch-bridge.service under a real systemd (systemd-nspawn, the host's /usr,
# a volatile root, as daemon_systemd.sh does for gearwatchd): a mosquitto broker in the
# container, gearwatchd.service replaying 6 s at its pace, gearwatch-bridge.service as
# `make install` writes it. A paho subscriber must get the levels over MQTT; the bridge must
# run as a dynamic user with its spool in /var/lib/private/gearwatch-bridge, answer a reload
# (SIGUSR1: a status line in the journal) and, stopped, set its online topics to false.
# Needs root and systemd-nspawn (systemd-container).
. tests/integration/lib/common.sh
. tests/integration/lib/nspawn.sh

nspawn_require
nspawn_prepare
cp "$LIB/mqtt_sub.py" "$gw/"
$PY "$LIB/gen_recording.py" "$gw/rec.wav" --seconds 6 --fault spall >/dev/null
port=$(free_tcp_port)
mport=$(free_tcp_port)
cat >"$gw/etc/gearwatch/gearwatch.conf" <<EOF
[daemon]
machine = rig7
[source]
type = replay
path = /opt/gw/rec.wav
realtime = true
[analysis]
block_carrier_revs = 8
[publish]
endpoint = tcp://127.0.0.1:$port
wait_for_subscriber = 10
[mqtt]
host = 127.0.0.1
port = $mport
site = yard
client_id = b1
[bridge]
status_interval_s = 1
EOF
cat >"$gw/mosq.conf" <<EOF
user root
listener $mport 127.0.0.1
allow_anonymous true
EOF
nspawn_unit gearwatchd
nspawn_unit gearwatch-bridge
cat >"$gw/probe.sh" <<EOF
#!/bin/sh
set -u
/usr/sbin/mosquitto -c /opt/gw/mosq.conf >/opt/out/mosq.log 2>&1 &
sleep 0.5
/usr/bin/python3 /opt/gw/mqtt_sub.py 127.0.0.1 $mport /opt/out/sub.jsonl --topic 'gearwatch/#' \\
	--ready /opt/out/sub.ready --stop /opt/out/sub.stop --timeout 40 &
sub=\$!
n=0
while [ ! -e /opt/out/sub.ready ] && [ \$n -lt 100 ]; do sleep 0.1; n=\$((n + 1)); done
systemctl start gearwatch-bridge.service
echo "bridge_start_rc \$?"
sleep 0.5
systemctl start gearwatchd.service
pid=\$(systemctl show -p MainPID --value gearwatch-bridge.service)
echo "uid \$(sed -n 's/^Uid:[[:space:]]*\([0-9]*\).*/\1/p' /proc/\$pid/status)"
n=0
while [ "\$(systemctl show -p ActiveState --value gearwatchd.service)" != inactive ] && [ \$n -lt 200 ]; do
	sleep 0.1
	n=\$((n + 1))
done
sleep 1.5
systemctl reload gearwatch-bridge.service
echo "reload_rc \$?"
sleep 0.5
/opt/gw/bin/gearwatch bridge -c /opt/gw/etc/gearwatch/gearwatch.conf --status --state-directory /var/lib/private/gearwatch-bridge >/opt/out/status.json
echo "status_rc \$?"
echo "state_dir \$(stat -c '%a' /var/lib/private/gearwatch-bridge)"
systemctl stop gearwatch-bridge.service
echo "stop_result \$(systemctl show -p Result --value gearwatch-bridge.service)"
sleep 0.5
touch /opt/out/sub.stop
wait \$sub
journalctl -u gearwatch-bridge.service -o cat --no-pager >/opt/out/journal.txt
echo "done"
EOF
nspawn_boot 90 gearwatchd gearwatch-bridge
$PY - "$tmp/out" <<'PYEOF'
import json, os, sys
sys.path.insert(0, "tests/integration/lib")
from probe import Probe
d = sys.argv[1]
p = Probe(d, tail=2000)
got, journal, want = p.got, p.journal, p.want
want(got["bridge_start_rc"] == "0", "systemctl start gearwatch-bridge")
want(got["uid"] not in ("", "0"), "a dynamic user, not root")
want(got["reload_rc"] == "0" and "status: mqtt connected" in journal, "reload: the status line")
want(got["status_rc"] == "0", "gearwatch bridge --status")
want(got["state_dir"] == "750", "StateDirectoryMode")
want(got["stop_result"] == "success", "a clean stop")
sub = [json.loads(l) for l in open(os.path.join(d, "sub.jsonl"))]
levels = [json.loads(m["payload"])["seq"] for m in sub if m["topic"] == "gearwatch/yard/rig7/levels"]
want(levels and levels == list(range(levels[0], levels[0] + len(levels))) and len(levels) >= 4,
     "levels over MQTT: %s" % levels)
online = [m["payload"] for m in sub if m["topic"] == "gearwatch/yard/bridge/b1/online"]
want(online and online[0] == "true" and online[-1] == "false", "the bridge's online: %s" % online)
st = json.load(open(os.path.join(d, "status.json")))
want(st["mqtt"]["connected"] and st["mqtt"]["delivered"]["levels"] == len(levels),
     "the status: %s" % st["mqtt"])
print("under systemd: uid %s, %d levels over MQTT, online %s, status and reload OK" %
      (got["uid"], len(levels), "->".join(online)))
PYEOF
