#!/usr/bin/env python3
"""Drives the live page's controls over chromium's DevTools protocol and checks what each
changes: the Γ slider and the f slider (the drive of the frames that follow), pause (no step
while paused, steps again after), the air box (a new bed with air, the sliders kept) and reset
(a new bed with a new seed). Each change is waited for as a state the page shows
(window.vibrobedLive()), not for a time. scripts/test-web.sh runs it.

usage: web_controls.py URL   (the page's base URL, e.g. http://127.0.0.1:8000/index.html)
Prints each check with what the page showed; exits 0 when all hold, 1 otherwise.
"""

import json
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

from web_browser import FLAGS, Socket, chromium

# how long one change may take to show (SwiftShader steps a bed with air slowly); a hang, not
# a slow machine, runs past it
WAIT_S = 300


class Page:
    def __init__(self, url):
        self.profile = tempfile.mkdtemp(prefix="vibrobed-chromium-")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.proc = subprocess.Popen([chromium(), *FLAGS, f"--remote-debugging-port={port}",
                                      f"--user-data-dir={self.profile}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline, targets = time.time() + 60, None
        while time.time() < deadline and not targets:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                    targets = [t for t in json.load(r) if t.get("type") == "page"]
            except OSError:
                time.sleep(0.2)
        if not targets:
            raise SystemExit("error: chromium did not open its DevTools port")
        self.ws = Socket(targets[0]["webSocketDebuggerUrl"])
        self.ws.s.settimeout(10)
        self.n = 0
        self.call("Runtime.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=1000, height=1000,
                  deviceScaleFactor=1, mobile=False)
        self.call("Page.navigate", url=url)

    def call(self, method, **params):
        """Sends a command and returns its result, failing on a page error meanwhile."""
        self.n += 1
        me = self.n
        self.ws.send(json.dumps({"id": me, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == me:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            if m.get("method") == "Runtime.consoleAPICalled":
                args = m["params"].get("args", [])
                line = " ".join(str(x.get("value", "")) for x in args)
                if line.startswith("vibrobed-web-error"):
                    raise RuntimeError(f"the page failed: {line}")
            elif m.get("method") == "Runtime.exceptionThrown":
                d = m["params"]["exceptionDetails"]
                raise RuntimeError(f"page exception: {d.get('exception', {}).get('description', d.get('text'))}")

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails'].get('text')}")
        return r["result"].get("value")

    def live(self):
        return self.eval("window.vibrobedLive ? window.vibrobedLive() : null")

    def until(self, what, ok):
        """Polls the page's state until ok(state) holds; the state then."""
        deadline = time.time() + WAIT_S
        while time.time() < deadline:
            s = self.live()
            if s and ok(s):
                return s
            time.sleep(0.1)
        raise RuntimeError(f"{what}: not shown within {WAIT_S} s; the page shows {self.live()}")

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


def slide(page, el, value):
    """Moves a slider to `value` as a user does: its value, then its input event."""
    page.eval(f"(() => {{ const e = document.getElementById('{el}'); e.value = {value}; "
              "e.dispatchEvent(new Event('input')); })()")


def click(page, el):
    page.eval(f"document.getElementById('{el}').click()")


def main():
    base = sys.argv[1]
    page = Page(f"{base}?scenario=mixture-a-vacuum&settle=0&spf=64&seed=5")
    checks = []

    def check(name, good, shown):
        checks.append(good)
        print(f"{'ok  ' if good else 'FAIL'} {name}: {shown}", flush=True)

    try:
        shaking = lambda s: s["frame"] and not s["frame"]["settling"] and s["frame"]["steps"] > 0
        s = page.until("the first frames", shaking)
        check("the page shakes Mixture A in vacuum, seed 5", s["seed"] == 5 and s["air"] is False,
              f"seed {s['seed']}, air {s['air']}, f {s['frame']['frequency']} Hz, "
              f"Γ {s['frame']['gamma']:.3f}, step {s['frame']['steps']}")
        f0 = s["frame"]["frequency"]

        slide(page, "gamma", 2.0)
        s = page.until("Γ = 2", lambda s: abs(s["frame"]["gamma"] - 2.0) < 1e-9)
        check("the Γ slider: the frames' drive takes Γ = 2.0 at the end of a cycle, f kept",
              s["frame"]["frequency"] == f0, f"Γ {s['frame']['gamma']}, f {s['frame']['frequency']} Hz")

        slide(page, "f", 25)
        s = page.until("f = 25 Hz", lambda s: s["frame"]["frequency"] == 25)
        check("the f slider: the drive takes f = 25 Hz, Γ kept",
              abs(s["frame"]["gamma"] - 2.0) < 1e-9, f"f {s['frame']['frequency']} Hz, Γ {s['frame']['gamma']}")

        click(page, "pause")
        s = page.until("paused", lambda s: s["controls"]["paused"])
        # a step in flight when the button was pressed may still land: the count is taken once
        # the loop has gone round with the pause on
        t0 = s["ticks"]
        s = page.until("the loop going round paused", lambda s: s["ticks"] >= t0 + 2)
        steps0, t1 = s["frame"]["steps"], s["ticks"]
        s = page.until("20 more turns of the loop", lambda s: s["ticks"] >= t1 + 20)
        check("pause: no step over 20 turns of the page's loop, the button says 'go on'",
              s["frame"]["steps"] == steps0 and s["controls"]["pause_label"] == "go on",
              f"step {steps0} → {s['frame']['steps']} over {s['ticks'] - t1} turns, "
              f"button {s['controls']['pause_label']!r}")
        click(page, "pause")
        s = page.until("going on", lambda s: s["frame"]["steps"] > steps0)
        check("go on: the bed steps again, the button says 'pause'",
              s["controls"]["pause_label"] == "pause", f"step {steps0} → {s['frame']['steps']}")

        gen = s["generation"]
        click(page, "air")
        s = page.until("a new bed with air",
                       lambda s: s["generation"] > gen and s["air"] is True and shaking(s))
        check("the air box: a new bed with air, the same seed, the sliders' f and Γ",
              s["seed"] == 5 and s["frame"]["frequency"] == 25
              and abs(s["frame"]["gamma"] - 2.0) < 1e-9,
              f"air {s['air']}, seed {s['seed']}, f {s['frame']['frequency']} Hz, "
              f"Γ {s['frame']['gamma']}, step {s['frame']['steps']}")

        gen, before = s["generation"], s["frame"]["steps"]
        click(page, "reset")
        s = page.until("a new bed after reset", lambda s: s["generation"] > gen and shaking(s))
        check("reset: a new bed, from its fill, with a new seed shown beside the button",
              s["seed"] != 5 and s["seed"] == s["controls"]["seed"] and s["air"] is True,
              f"seed {s['seed']} (shown {s['controls']['seed']}), step {s['frame']['steps']} "
              f"(was {before}), air {s['air']}")
        check("no message on the page", s["message"] == "", repr(s["message"]))
    except RuntimeError as e:
        print(f"FAIL {e}", flush=True)
        checks.append(False)
    finally:
        page.close()
    print(f"controls: {sum(checks)} of {len(checks)} checks hold")
    return 0 if checks and all(checks) else 1


if __name__ == "__main__":
    sys.exit(main())
