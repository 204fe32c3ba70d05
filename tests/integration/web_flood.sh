# gearwatch web under a flood from one address (127.0.0.1), while a well-behaved client on
# another (127.0.0.2) asks /api/status twice a second: 40 slow clients that send a header
# byte a second, 300 connections opened and closed, 100 that connect and say nothing, 50
# requests with a 64 kB header, 200 bad requests; and from a third address 10 /events streams
# (past max_clients = 4). The
# well-behaved client gets every answer within 2 s, the server's RSS grows by at most
# GW_WEB_FLOOD_RSS_MB (20), the limits are what refuse the rest (per address, header size,
# live clients), and the server stops on SIGTERM in bounded time. About 20 s.
. tests/integration/lib/common.sh

mkdir -p "$tmp/state"
cat >"$tmp/w.conf" <<EOF
[publish]
endpoint = ipc://$tmp/pub.sock
[state]
directory = $tmp/state
[web]
max_connections = 64
max_per_ip = 16
max_clients = 4
timeout_s = 3
EOF
port=$($PY -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$GW" web -c "$tmp/w.conf" --listen "0.0.0.0:$port" --ready-file "$tmp/ready" 2>"$tmp/web.err" &
web_pid=$!
pids="$pids $web_pid"
# 0.0.0.0 is refused without TLS: the config must allow it
sleep 0.5
gw_running "$web_pid" && fail "plain HTTP on 0.0.0.0 without allow_plaintext_remote was accepted"
grep -q "reachable from the network" "$tmp/web.err" || fail "$(cat "$tmp/web.err")"
echo "allow_plaintext_remote = yes" >>"$tmp/w.conf"
"$GW" web -c "$tmp/w.conf" --listen "0.0.0.0:$port" --ready-file "$tmp/ready" 2>"$tmp/web.err" &
web_pid=$!
pids="$pids $web_pid"
wait_file "$tmp/ready" 10

$PY - "$port" "$web_pid" "${GW_WEB_FLOOD_RSS_MB:-20}" "${GW_SANITIZE:-}" <<'PYEOF' || fail "flood: $(tail -5 "$tmp/web.err")"
import http.client, socket, sys, threading, time
port, pid, rss_mb, sanitize = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]

def rss():
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0

def good(path="/api/status"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=5, source_address=("127.0.0.2", 0))
    t = time.time()
    c.request("GET", path)
    r = c.getresponse()
    r.read()
    c.close()
    return r.status, time.time() - t

for _ in range(5):
    good()
rss0 = rss()
stop = threading.Event()
slow_socks, lock = [], threading.Lock()
worst = [0.0]
answers = [0]
failures = []

def well_behaved():
    while not stop.is_set():
        try:
            s, dt = good()
            if s != 200:
                failures.append(f"status {s}")
            worst[0] = max(worst[0], dt)
            answers[0] += 1
        except Exception as e:
            failures.append(repr(e))
        time.sleep(0.5)

def slowloris(i):
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
    except OSError:
        return
    with lock:
        slow_socks.append(s)
    head = b"GET /api/status HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 200
    for b in head:
        if stop.is_set():
            break
        try:
            s.send(bytes([b]))
        except OSError:
            return
        time.sleep(1)

def churn(n):
    for _ in range(n):
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=2)
            s.close()
        except OSError:
            pass

def silent(n):
    held = []
    for _ in range(n):
        try:
            held.append(socket.create_connection(("127.0.0.1", port), timeout=2))
        except OSError:
            pass
    time.sleep(5)
    for s in held:
        s.close()

refused = {"header": 0, "other": 0, "per_ip": 0}
def big_headers(n):
    for _ in range(n):
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(b"GET /api/status HTTP/1.1\r\nHost: x\r\nX-Big: " + b"b" * 65536 + b"\r\n\r\n")
            data = s.recv(200)
            if data.startswith(b"HTTP/1.1 431") or data.startswith(b"HTTP/1.1 413") or data == b"":
                refused["header"] += 1
            elif data.startswith(b"HTTP/1.1 200"):
                failures.append("a 64 kB header was answered 200")
            s.close()
        except OSError:
            refused["header"] += 1

events = {"ok": 0, "busy": 0}
def streams(n):
    held = []
    for _ in range(n):
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=3,
                                         source_address=("127.0.0.3", 0))
            s.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
            d = s.recv(100)
            if b" 200 " in d[:16]:
                events["ok"] += 1
            elif b" 503 " in d[:16]:
                events["busy"] += 1
            held.append(s)
        except OSError:
            pass
    time.sleep(3)
    for s in held:
        s.close()

def bad(n):
    for i in range(n):
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=3)
            c.request("GET", ["/%zz", "/../x", "/api/trend?points=-1", "/api/nosuch", "/x%00"][i % 5])
            c.getresponse().read()
            c.close()
        except Exception:
            pass

t0 = time.time()
wb = threading.Thread(target=well_behaved)
wb.start()
work = [threading.Thread(target=slowloris, args=(i,)) for i in range(40)]
work += [threading.Thread(target=churn, args=(300,)), threading.Thread(target=silent, args=(100,)),
         threading.Thread(target=big_headers, args=(50,)), threading.Thread(target=streams, args=(10,)),
         threading.Thread(target=bad, args=(200,))]
for t in work:
    t.start()
time.sleep(12)
rss_peak = rss()
stop.set()
for t in work:
    t.join(20)
wb.join(10)
with lock:
    for s in slow_socks:
        s.close()
elapsed = time.time() - t0
print(f"well-behaved: {answers[0]} answers, slowest {worst[0]:.3f} s; rss {rss0:.1f} -> {rss_peak:.1f} MB; "
      f"64 kB headers refused {refused['header']}/50; /events 200 x{events['ok']}, 503 x{events['busy']}; {elapsed:.1f} s")
assert not failures, failures[:5]
assert answers[0] >= 20, answers
assert worst[0] < 2.0, worst
assert refused["header"] == 50, refused
# max_clients = 4 of the 10 from a third address
assert events["ok"] == 4 and events["busy"] == 6, events
if not sanitize:
    assert rss_peak - rss0 <= rss_mb, (rss0, rss_peak)
# and afterwards it answers everyone again
s, dt = good()
assert s == 200, s
c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
c.request("GET", "/api/status")
assert c.getresponse().status == 200
PYEOF
t0=$(date +%s)
kill -TERM "$web_pid"
wait "$web_pid" || fail "gearwatch web exit $? after SIGTERM"
[ $(($(date +%s) - t0)) -le 5 ] || fail "SIGTERM took more than 5 s"
# libmicrohttpd's complaints were bounded, not one line per refused connection
lines=$(grep -c "libmicrohttpd" "$tmp/web.err" || true)
[ "$lines" -le 40 ] || fail "$lines lines of libmicrohttpd messages: $(head -5 "$tmp/web.err")"
echo "web_flood: ok ($lines log lines)"
