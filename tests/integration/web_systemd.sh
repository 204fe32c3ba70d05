# The dashboard's unit under a real systemd, beside the daemon's: a container (systemd-nspawn,
# the host's /usr, a volatile root) runs gearwatchd.service on a replay until the end of its
# input, which leaves its history in the state directory; then gearwatch-web.service as
# `make install` writes it (gearwatchd's dynamic user, the state directory read-only) serves
# that history with the daemon stopped: the page, /api/status and a trend, from a probe on
# loopback. Then the daemon again, beside the dashboard. Needs root and systemd-nspawn.
. tests/integration/lib/common.sh
. tests/integration/lib/nspawn.sh

nspawn_require
nspawn_prepare
mkdir -p "$gw/share/gearwatch/web"
cp web/index.html web/app.js web/style.css "$gw/share/gearwatch/web/"
$PY "$LIB/gen_recording.py" "$gw/rec.wav" --seconds 8 --fault spall >/dev/null
port=$(free_tcp_port)
web_port=$(free_tcp_port)
cat >"$gw/etc/gearwatch/gearwatch.conf" <<EOF
[source]
type = replay
path = /opt/gw/rec.wav
realtime = false
[analysis]
block_carrier_revs = 8
[publish]
endpoint = tcp://127.0.0.1:$port
[web]
listen = 127.0.0.1:$web_port
EOF
nspawn_unit gearwatchd
nspawn_unit gearwatch-web
cat >"$gw/probe.sh" <<EOF
#!/bin/sh
# inside the container: "key value" lines, and the answers in files
set -u
state() { systemctl show -p ActiveState --value "\$1"; }
wait_inactive() {
	n=0
	while [ "\$(state "\$1")" != inactive ] && [ \$n -lt 150 ]; do sleep 0.1; n=\$((n + 1)); done
}
uid_of() {
	sed -n 's/^Uid:[[:space:]]*\([0-9]*\).*/\1/p' "/proc/\$(systemctl show -p MainPID --value "\$1")/status" 2>/dev/null
}
systemctl start gearwatchd.service
echo "daemon_start_rc \$?"
wait_inactive gearwatchd.service
echo "daemon_result \$(systemctl show -p Result --value gearwatchd.service)"
echo "history \$(stat -c %s /var/lib/private/gearwatch/history.sqlite 2>/dev/null || echo none)"
systemctl start gearwatch-web.service
echo "web_start_rc \$?"
n=0
until curl -sf -o /opt/out/index.html http://127.0.0.1:$web_port/ || [ \$n -gt 50 ]; do sleep 0.1; n=\$((n + 1)); done
curl -s -o /opt/out/status.json -w '%{http_code}' http://127.0.0.1:$web_port/api/status >/opt/out/status.code
curl -s -o /opt/out/trend.json -w '%{http_code}' "http://127.0.0.1:$web_port/api/trend?feature=levels.ring_a.rms&from=-10m&to=now&points=600" >/opt/out/trend.code
curl -s -o /dev/null -w '%{http_code}' http://127.0.0.1:$web_port/js/dygraph.min.js >/opt/out/js.code
echo "web_state \$(state gearwatch-web.service)"
echo "web_uid \$(uid_of gearwatch-web.service)"
# the daemon again, paced this time, beside the dashboard, which must keep reading
mkdir -p /etc/systemd/system/gearwatchd.service.d
printf '[Service]\nExecStart=\nExecStart=/opt/gw/sbin/gearwatchd --config /opt/gw/etc/gearwatch/paced.conf\n' \
	>/etc/systemd/system/gearwatchd.service.d/paced.conf
systemctl daemon-reload
systemctl start gearwatchd.service
sleep 1
echo "daemon_uid \$(uid_of gearwatchd.service)"
curl -s -o /opt/out/status2.json -w '%{http_code}' http://127.0.0.1:$web_port/api/status >/opt/out/status2.code
wait_inactive gearwatchd.service
echo "web_state2 \$(state gearwatch-web.service)"
systemctl stop gearwatch-web.service
echo "web_result \$(systemctl show -p Result --value gearwatch-web.service)"
journalctl -u gearwatch-web.service -u gearwatchd.service -o cat --no-pager >/opt/out/journal.txt
echo "done"
EOF
sed 's/^realtime = false/realtime = true/' "$gw/etc/gearwatch/gearwatch.conf" >"$gw/etc/gearwatch/paced.conf"

nspawn_boot 120 gearwatchd gearwatch-web
$PY - "$tmp/out" <<'PYEOF'
import json, os, sys
sys.path.insert(0, "tests/integration/lib")
from probe import Probe
p = Probe(sys.argv[1])
got, read, want = p.got, p.read, p.want
want(got["daemon_start_rc"] == "0" and got["daemon_result"] == "success", "gearwatchd ran to the end")
want(got["history"] not in ("none", "0"), "its history in the state directory")
want(got["web_start_rc"] == "0" and got["web_state"] == "active", "gearwatch-web started")
want("<title>" in read("index.html"), "the page")
want(read("status.code") == "200", "/api/status: %s %s" % (read("status.code"), read("status.json")[:300]))
m = json.loads(read("status.json"))["machines"][0]
want(m["machine"] == "rig1" and m["daemon_state"] == "stopped", "the machine from the history")
want(read("trend.code") == "200", "/api/trend: %s %s" % (read("trend.code"), read("trend.json")[:300]))
points = len(json.loads(read("trend.json"))["points"])
want(points >= 5, "a trend with points: %s" % read("trend.json")[:400])
want(read("js.code") == "200", "the charting library from Debian under /js/")
want(got["web_uid"] not in ("", "0") and got["web_uid"] == got["daemon_uid"],
     "one dynamic user for both, not root")
want(read("status2.code") == "200" and got["web_state2"] == "active",
     "still serving while the daemon ran again beside it")
want(got["web_result"] == "success", "a clean stop")
print("under systemd: gearwatch-web as uid %s served the stopped daemon's history (%s bytes): "
      "the page, status, a trend of %d points; and while the daemon ran again beside it"
      % (got["web_uid"], got["history"], points))
PYEOF
