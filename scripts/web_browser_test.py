#!/usr/bin/env python3
"""The DevTools client of web_browser.py against a local socket pair: a message split across
reads and socket timeouts (a 64-bit length, a 16-bit one, fragments) arrives whole and in order,
and a closed connection ends the read with EOFError instead of a spin. scripts/test-web.sh runs it
first."""

import importlib.util
import os
import socket
import struct
import sys

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("web_browser", os.path.join(here, "web_browser.py"))
wb = importlib.util.module_from_spec(spec)
spec.loader.exec_module(wb)


def frame(opcode_fin, payload):
    n = len(payload)
    if n < 126:
        head = bytes([opcode_fin, n])
    elif n < 65536:
        head = bytes([opcode_fin, 126]) + struct.pack(">H", n)
    else:
        head = bytes([opcode_fin, 127]) + struct.pack(">Q", n)
    return head + payload


def main():
    a, b = socket.socketpair()
    ws = wb.Socket.over(a)
    a.settimeout(0.2)
    first, second = b"x" * 70000, b"y" * 300
    # a text message in two fragments (the first not final, the second a continuation), then
    # a short one
    data = frame(0x01, first) + frame(0x80, second) + frame(0x81, b"hello")
    timeouts = 0
    for cut in (5, 40000, len(data)):
        b.sendall(data[:cut])
        data = data[cut:]
        try:
            got = ws.recv()
            break
        except socket.timeout:
            timeouts += 1
    else:
        sys.exit("FAIL: the split message never arrived")
    ok = got == (first + second).decode() and ws.recv() == "hello"
    print(f"split message: {len(got)} characters after {timeouts} timeouts, next 'hello': {ok}")
    if not ok or timeouts != 2:
        sys.exit("FAIL: a message split across timeouts was not read whole and in order")
    b.close()
    try:
        ws.recv()
        sys.exit("FAIL: a closed connection gave a message")
    except EOFError as e:
        print(f"closed connection: EOFError ({e})")
    print("web_browser.py's framing: ok")


if __name__ == "__main__":
    main()
