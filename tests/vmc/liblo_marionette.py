# SPDX-License-Identifier: MIT
#
# A VMC receiver (Marionette) built on liblo, an OSC implementation we did not write: it stands in for
# EVMC4U, VMC4UE and VMCLiveLink in the tests. Run with /usr/bin/python3 (Debian's python3-liblo).
#
#   liblo_marionette.py SECONDS FRAMES
#
# Prints {"port":N} once listening on 127.0.0.1, then one JSON line per datagram received, as liblo
# decoded it, until FRAMES frames (datagrams ending in /VMC/Ext/Blend/Apply) or SECONDS pass, or, once
# frames have come, IDLE_SECONDS pass without a datagram (the sender is done: a frame the server did not
# send while it built its retarget never comes):
#   {"size":BYTES,"bundle":true,"messages":[[address,types,[args...]],...]}
# and last {"done":true,"frames":F,"datagrams":D}. Floats print as %.9g so they read back exactly.
#
# Datagrams arrive on a plain socket first (to see each one's size), then go to a liblo server over
# loopback to be decoded.
import json
import select
import socket
import sys
import time

IDLE_SECONDS = 2.0

try:
    import liblo
except ImportError as e:
    print(json.dumps({"error": "cannot import liblo (apt install python3-liblo): %s" % e}), flush=True)
    sys.exit(2)


def value(tag, v):
    if tag == "f" or tag == "d":
        return "%.9g" % v
    if tag in "ih":
        return str(v)
    if tag in "sS":
        return json.dumps(v)
    return json.dumps(str(v))


def main():
    seconds, frames_wanted = float(sys.argv[1]), int(sys.argv[2])
    decoder = liblo.Server()
    messages, bundles = [], []
    decoder.add_method(None, None, lambda path, args, types, src: messages.append((path, types, args)))
    decoder.add_bundle_handlers(lambda t, _: bundles.append(t), lambda _: None)
    relay = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inbox = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inbox.bind(("127.0.0.1", 0))
    inbox.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    print('{"port":%d}' % inbox.getsockname()[1], flush=True)
    deadline = time.monotonic() + seconds
    frames = datagrams = 0
    last = time.monotonic()
    while frames < frames_wanted and time.monotonic() < deadline:
        ready, _, _ = select.select([inbox], [], [], 0.05)
        if not ready:
            if frames and time.monotonic() - last > IDLE_SECONDS:
                break
            continue
        data = inbox.recv(65536)
        last = time.monotonic()
        datagrams += 1
        del messages[:]
        del bundles[:]
        relay.sendto(data, ("127.0.0.1", decoder.port))
        decoder.recv(500)  # one datagram: every message of the bundle is dispatched by this call
        out = ",".join('[%s,%s,[%s]]' % (json.dumps(p), json.dumps(t), ",".join(value(k, v) for k, v in zip(t, a)))
                       for p, t, a in messages)
        print('{"size":%d,"bundle":%s,"messages":[%s]}' % (len(data), "true" if bundles else "false", out), flush=True)
        if messages and messages[-1][0] == "/VMC/Ext/Blend/Apply":
            frames += 1
    print('{"done":true,"frames":%d,"datagrams":%d}' % (frames, datagrams), flush=True)


main()
