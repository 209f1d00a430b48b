# SPDX-License-Identifier: MIT
#
# A VMC sender (Performer) built on liblo, an OSC implementation we did not write: it replays what
# liblo_marionette.py received, each datagram re-encoded by liblo as a bundle of the same messages, to
# 127.0.0.1:PORT, pausing after each frame (a datagram ending in /VMC/Ext/Blend/Apply). Run with
# /usr/bin/python3 (Debian's python3-liblo).
#
#   liblo_performer.py MARIONETTE_OUTPUT PORT [SECONDS_PER_FRAME]
#
# Prints {"datagrams":D,"frames":F} when done.
import json
import sys
import time

try:
    import liblo
except ImportError as e:
    print(json.dumps({"error": "cannot import liblo (apt install python3-liblo): %s" % e}), flush=True)
    sys.exit(2)


def main():
    path, port = sys.argv[1], int(sys.argv[2])
    pause = float(sys.argv[3]) if len(sys.argv) > 3 else 0.004
    target = liblo.Address("127.0.0.1", port, liblo.UDP)
    datagrams = frames = 0
    with open(path) as lines:
        for line in lines:
            d = json.loads(line)
            if "messages" not in d:
                continue
            bundle = liblo.Bundle()
            for address, types, args in d["messages"]:
                m = liblo.Message(address)
                for t, v in zip(types, args):
                    m.add((t, v))
                bundle.add(m)
            liblo.send(target, bundle)
            datagrams += 1
            if d["messages"] and d["messages"][-1][0] == "/VMC/Ext/Blend/Apply":
                frames += 1
                time.sleep(pause)
    print(json.dumps({"datagrams": datagrams, "frames": frames}), flush=True)


main()
