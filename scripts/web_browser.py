#!/usr/bin/env python3
"""Drives headless chromium over its DevTools protocol (the standard library only): loads a
page, collects the console lines that start with given prefixes, and can take a screenshot once
a line has appeared. scripts/test-web.sh uses it.

usage: web_browser.py URL --wait PREFIX [--wait PREFIX ...] [--screenshot FILE --after PREFIX]
                      [--timeout S]
Prints every console line that starts with 'vibrobed-web' as it comes; exits 0 once every
--wait prefix has been seen (and the screenshot written), 1 on a timeout or a
'vibrobed-web-error' line.
"""

import argparse
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request

FLAGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--enable-unsafe-webgpu",
    "--enable-unsafe-swiftshader", "--use-webgpu-adapter=swiftshader", "--no-first-run",
    "--no-default-browser-check", "--disable-extensions", "--window-size=1000,800",
    "--hide-scrollbars", "--mute-audio",
]


class Socket:
    """A minimal WebSocket client (RFC 6455): text frames, client frames masked."""

    def __init__(self, url):
        assert url.startswith("ws://")
        host, _, path = url[5:].partition("/")
        h, _, p = host.partition(":")
        self.s = socket.create_connection((h, int(p or 80)), timeout=10)
        key = base64.b64encode(os.urandom(16)).decode()
        self.s.sendall((f"GET /{path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\n"
                        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                        "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            c = self.s.recv(1)
            if not c:
                raise EOFError("the browser closed the connection during the handshake")
            head += c
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise RuntimeError(f"no websocket: {head[:200]!r}")
        self._reset()

    @classmethod
    def over(cls, s):
        """A client on socket `s`, already past its handshake (web_browser_test.py's pair)."""
        ws = cls.__new__(cls)
        ws.s = s
        ws._reset()
        return ws

    def _reset(self):
        # what has come of the next frame, and of the message its frames make up
        self.buf = b""
        self.message = b""

    def send(self, text):
        data = text.encode()
        n = len(data)
        head = bytes([0x81])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 65536:
            head += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)
        self.s.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _frame(self):
        """One whole frame from the buffer (consumed), or None while it is incomplete."""
        b = self.buf
        if len(b) < 2:
            return None
        n, at = b[1] & 0x7F, 2
        if n == 126:
            if len(b) < 4:
                return None
            n, at = struct.unpack(">H", b[2:4])[0], 4
        elif n == 127:
            if len(b) < 10:
                return None
            n, at = struct.unpack(">Q", b[2:10])[0], 10
        if len(b) < at + n:
            return None
        self.buf = b[at + n:]
        return b[0], b[at:at + n]

    def recv(self):
        """The next whole message. A socket timeout leaves what was read in the buffer, so the
        next call goes on where this one stopped."""
        while True:
            frame = self._frame()
            if frame is None:
                chunk = self.s.recv(1 << 16)
                if not chunk:
                    raise EOFError("the browser closed the connection")
                self.buf += chunk
                continue
            b0, payload = frame
            if b0 & 0x0F == 8:
                raise EOFError("the browser closed the websocket")
            self.message += payload
            if b0 & 0x80:
                message, self.message = self.message, b""
                return message.decode()


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("error: no chromium on PATH (apt-get install chromium)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url")
    ap.add_argument("--wait", action="append", default=[], help="console prefix to wait for")
    ap.add_argument("--screenshot", help="PNG to write once --after's line has appeared")
    ap.add_argument("--after", help="console prefix after which the screenshot is taken")
    ap.add_argument("--settle", type=float, default=1.0, help="seconds between that line and the shot")
    ap.add_argument("--timeout", type=float, default=240.0)
    a = ap.parse_args()

    profile = tempfile.mkdtemp(prefix="vibrobed-chromium-")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([chromium(), *FLAGS, f"--remote-debugging-port={port}",
                             f"--user-data-dir={profile}", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen = {}
    try:
        deadline = time.time() + a.timeout
        targets = None
        while time.time() < deadline:
            if proc.poll() is not None:
                sys.exit(f"error: chromium exited (status {proc.returncode}) before it opened its DevTools port")
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                    targets = [t for t in json.load(r) if t.get("type") == "page"]
                if targets:
                    break
            except OSError:
                pass
            time.sleep(0.2)
        if not targets:
            sys.exit("error: chromium did not open its DevTools port")
        ws = Socket(targets[0]["webSocketDebuggerUrl"])
        ws.s.settimeout(5)
        ids = iter(range(1, 1 << 30))

        def call(method, **params):
            n = next(ids)
            ws.send(json.dumps({"id": n, "method": method, "params": params}))
            return n

        call("Runtime.enable")
        call("Page.enable")
        call("Inspector.enable")
        # one layout whatever the window: 1000 x 1000 CSS pixels, one device pixel each
        call("Emulation.setDeviceMetricsOverride", width=1000, height=1000, deviceScaleFactor=1,
             mobile=False)
        call("Page.navigate", url=a.url)
        shot_id = None
        shot_at = None
        while time.time() < deadline:
            if shot_at is not None and shot_id is None and time.time() >= shot_at:
                shot_id = call("Page.captureScreenshot", format="png")
            if proc.poll() is not None:
                print(f"error: chromium exited (status {proc.returncode}) before the page was done",
                      file=sys.stderr)
                return 1
            try:
                m = json.loads(ws.recv())
            except socket.timeout:
                continue
            except EOFError as e:
                print(f"error: {e}", file=sys.stderr)
                return 1
            if m.get("method") == "Runtime.consoleAPICalled":
                args = m["params"].get("args", [])
                line = " ".join(str(x.get("value", "")) for x in args)
                if line.startswith("vibrobed-web"):
                    print(line, flush=True)
                    head = line.split(" ", 1)[0]
                    seen.setdefault(head, line)
                    if head == "vibrobed-web-error":
                        return 1
                    if a.after and head == a.after and shot_at is None:
                        shot_at = time.time() + a.settle
            elif m.get("method") == "Runtime.exceptionThrown":
                d = m["params"]["exceptionDetails"]
                print("page exception:", d.get("exception", {}).get("description", d.get("text")), flush=True)
                return 1
            elif m.get("method") == "Inspector.targetCrashed":
                print("error: the page's renderer crashed", file=sys.stderr)
                return 1
            elif shot_id is not None and m.get("id") == shot_id:
                with open(a.screenshot, "wb") as f:
                    f.write(base64.b64decode(m["result"]["data"]))
                print(f"screenshot: {a.screenshot}", flush=True)
                shot_id = -1
            done = all(w in seen for w in a.wait) and (not a.screenshot or shot_id == -1)
            if done:
                return 0
        missing = [w for w in a.wait if w not in seen]
        print(f"error: timed out after {a.timeout:.0f} s waiting for {missing or 'the screenshot'}",
              file=sys.stderr)
        return 1
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
