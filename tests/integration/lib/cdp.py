"""A headless Chromium driven over the DevTools protocol, for the dashboard tests.

Debian's chromium-headless-shell is started with its own profile in a temp dir and
--remote-debugging-port=0; the port comes from the DevToolsActivePort file it writes. One
page target is opened and spoken to over its websocket (Debian's python3-websocket).

    with Browser(tmpdir) as b:
        b.open("http://127.0.0.1:8790/", width=1400, height=1800)
        b.wait("document.body.dataset.ready === 'yes'", 20)
        b.eval("document.title")
        b.screenshot("page.png")
"""
import base64
import json
import os
import shutil
import subprocess
import time
import urllib.request

import websocket

BINARIES = ("chromium-headless-shell", "chromium")


def find_binary():
    for name in BINARIES:
        path = shutil.which(name)
        if path:
            return path
    return None


class Browser:
    def __init__(self, tmpdir, binary=None):
        self.tmpdir = tmpdir
        self.binary = binary or find_binary()
        self.proc = None
        self.ws = None
        self.next_id = 0
        self.console = []

    def __enter__(self):
        profile = os.path.join(self.tmpdir, "chromium-profile")
        os.makedirs(profile, exist_ok=True)
        self.log = open(os.path.join(self.tmpdir, "chromium.log"), "w")
        self.proc = subprocess.Popen(
            [self.binary, "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
             "--no-first-run", "--hide-scrollbars", "--mute-audio",
             "--remote-debugging-port=0", "--remote-allow-origins=*",
             f"--user-data-dir={profile}", "about:blank"],
            stdout=self.log, stderr=self.log)
        port_file = os.path.join(profile, "DevToolsActivePort")
        deadline = time.time() + 20
        while not os.path.exists(port_file) or os.path.getsize(port_file) == 0:
            if time.time() > deadline or self.proc.poll() is not None:
                raise RuntimeError(f"{self.binary} did not start its DevTools port")
            time.sleep(0.05)
        time.sleep(0.1)
        self.port = int(open(port_file).read().split()[0])
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}/json/new?about:blank", method="PUT")
        target = json.load(urllib.request.urlopen(req, timeout=10))
        self.ws = websocket.create_connection(target["webSocketDebuggerUrl"], timeout=30,
                                              suppress_origin=True)
        self.call("Page.enable")
        self.call("Runtime.enable")
        return self

    def __exit__(self, *exc):
        try:
            if self.ws:
                self.ws.close()
        finally:
            if self.proc:
                self.proc.terminate()
                try:
                    self.proc.wait(10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
            self.log.close()

    def call(self, method, **params):
        self.next_id += 1
        my_id = self.next_id
        self.ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("method") == "Runtime.consoleAPICalled":
                self.console.append(" ".join(str(a.get("value", a.get("description", "")))
                                             for a in msg["params"]["args"]))
            elif msg.get("method") == "Runtime.exceptionThrown":
                d = msg["params"]["exceptionDetails"]
                self.console.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]

    def open(self, url, width=1400, height=1800):
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        self.call("Page.navigate", url=url)

    def eval(self, expr, await_promise=False):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True,
                      awaitPromise=await_promise)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails'].get('exception', {}).get('description')}")
        return r["result"].get("value")

    def wait(self, expr, seconds):
        deadline = time.time() + seconds
        while time.time() < deadline:
            try:
                if self.eval(expr):
                    return True
            except RuntimeError:
                pass
            time.sleep(0.1)
        return False

    def screenshot(self, path, full_page=True):
        params = {"format": "png", "captureBeyondViewport": full_page}
        r = self.call("Page.captureScreenshot", **params)
        with open(path, "wb") as f:
            f.write(base64.b64decode(r["data"]))
