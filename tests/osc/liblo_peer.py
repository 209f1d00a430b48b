# SPDX-License-Identifier: MIT
#
# The liblo side of tests/osc_liblo_test.cc: an OSC implementation we did not write, to check our codec against.
# Run with /usr/bin/python3 (Debian's python3-liblo).
#
#   liblo_peer.py receive   prints {"port":N}, then one JSON line per message and bundle boundary liblo
#                           decodes, until the message /end or 3 seconds pass
#   liblo_peer.py send N    sends the datagrams below to 127.0.0.1:N, then prints {"sent":count}
#
# Lines are built by hand so numbers print exactly as the C++ test formats them: float32 as %.9g,
# float64 as %.17g, time tags as their 64-bit integer.
import json
import sys
import time

try:
    import liblo
except ImportError as e:
    print(json.dumps({"error": "cannot import liblo (apt install python3-liblo): %s" % e}), flush=True)
    sys.exit(2)


def time_tag(seconds):
    # pyliblo hands time tags over as float seconds since 1900; the test uses values exact in a double.
    return int(round(seconds * 2**32))


def argument(tag, value):
    if tag in "ih":
        return str(value)
    if tag == "f":
        return "%.9g" % value
    if tag == "d":
        return "%.17g" % value
    if tag in "sSc":
        return json.dumps(value)
    if tag in "bm":
        return json.dumps(list(value), separators=(",", ":"))
    if tag == "t":
        return str(time_tag(value))
    return {"T": "true", "F": "false", "N": "null", "I": '"inf"'}[tag]


def receive():
    server = liblo.Server()
    done = []

    def on_message(path, args, types, src):
        print('{"address":%s,"types":%s,"args":[%s]}'
              % (json.dumps(path), json.dumps(types), ",".join(argument(t, v) for t, v in zip(types, args))),
              flush=True)
        if path == "/end":
            done.append(True)

    server.add_method(None, None, on_message)
    server.add_bundle_handlers(lambda t, _: print('{"bundle":"begin","time":%d}' % time_tag(t), flush=True),
                               lambda _: print('{"bundle":"end"}', flush=True))
    print('{"port":%d}' % server.port, flush=True)
    deadline = time.monotonic() + 3
    while not done and time.monotonic() < deadline:
        server.recv(50)


def send(port):
    target = liblo.Address("127.0.0.1", port, liblo.UDP)
    datagrams = [
        liblo.Message("/VMC/Ext/Bone/Pos", "Hips", 0.5, -1.25, 2.0, 0.0, 0.0, -0.5, 1.0),
        liblo.Message("/all", ("i", -7), ("f", 3.5), ("s", "text"), ("b", b"\x01\x02\x03"), ("h", 2**40 + 5),
                      ("t", 7.25), ("d", 0.1), ("S", "sym"), ("c", "A"), ("T",), ("F",), ("N",), ("I",),
                      ("m", (1, 0x90, 60, 127))),
        liblo.Bundle(100.5, liblo.Message("/x", 1), liblo.Message("/y", "two")),
        liblo.Bundle(liblo.Message("/z", 3.0)),  # pyliblo's default time tag is 0, not 1 ("immediately")
    ]
    for datagram in datagrams:
        liblo.send(target, datagram)
    print('{"sent":%d}' % len(datagrams), flush=True)


if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] == "receive":
        receive()
    elif len(sys.argv) == 3 and sys.argv[1] == "send":
        send(int(sys.argv[2]))
    else:
        sys.exit("usage: liblo_peer.py receive | send PORT")
