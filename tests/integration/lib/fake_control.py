"""A stand-in for gearwatchd's control socket, to test gearwatch ctl against what a daemon
under load does: answer busy at accept and close without reading, answer, or hang up.

fake_control.py PATH MODE N: MODE busy (every connection busy), busyN (N busy, then one
answer), hangup (close at once). Serves N connections, then prints how many it served."""
import socket
import sys

path, mode, total = sys.argv[1], sys.argv[2], int(sys.argv[3])
BUSY = b'{"ok":false,"error":"busy: 8 requests are being read; try again"}\n'
srv = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
srv.bind(path)
srv.listen(16)
open(path + ".ready", "w").close()
served = 0
while served < total:
    c, _ = srv.accept()
    served += 1
    if mode == "hangup":
        pass
    elif mode == "busy" or (mode.startswith("busy") and served <= int(mode[4:])):
        c.sendall(BUSY)
    else:
        req = c.recv(512)
        c.sendall(b'{"ok":true,"request":"%s"}\n' % req.strip())
    c.close()
print(served, flush=True)
