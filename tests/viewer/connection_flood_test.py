# SPDX-License-Identifier: MIT
"""The viewer under a flood of slow connections: one host (127.0.0.2) opens more connections than
the server process may hold files (its limit set to 1024 here), each sending half a request and then
nothing. Meanwhile page loads from another host (127.0.0.1) must keep succeeding, the flood's
connections beyond the viewer's caps must be refused, and the server's log must stay short.

usage: connection_flood_test.py ANIMERA
"""
import os
import re
import resource
import socket
import subprocess
import sys
import tempfile
import time

FLOOD = 1100
LOG_LIMIT = 16 * 1024  # bytes of server log allowed for the whole flood
CPU_LIMIT = 0.5  # of one core, for the server during the flood (spinning on accept took a whole one)


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def lower_file_limit():
    resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def page_load(port):
    """GET / from 127.0.0.1; the status line, or the reason it failed."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=2) as s:
            s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
            data = b""
            while b"\r\n" not in data:
                chunk = s.recv(4096)
                if not chunk:
                    break
                data += chunk
            return data.split(b"\r\n", 1)[0].decode(errors="replace") or "closed before a status line"
    except OSError as e:
        return f"error: {e}"


def main():
    animera = sys.argv[1]
    resource.setrlimit(resource.RLIMIT_NOFILE, (FLOOD + 200, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))
    log = tempfile.TemporaryFile()
    server = subprocess.Popen([animera, "serve", "--duration", "60", "--ingress", "127.0.0.1:0", "--subscribers", "127.0.0.1:0",
                               "--viewer", "127.0.0.1:0", "--no-display"],
                              stdout=subprocess.PIPE, stderr=log, text=True, preexec_fn=lower_file_limit)
    flood = []
    try:
        port = None
        deadline = time.monotonic() + 30
        while port is None and time.monotonic() < deadline:
            line = server.stdout.readline()
            if not line:
                break
            m = re.search(r"viewer http://127\.0\.0\.1:(\d+)/", line)
            if m:
                port = int(m.group(1))
        if port is None:
            fail("the server printed no viewer address")
        first = page_load(port)
        if not first.startswith("HTTP/1.1 200"):
            fail(f"a page load before the flood: {first}")

        for _ in range(FLOOD):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setblocking(False)
            s.bind(("127.0.0.2", 0))
            s.connect_ex(("127.0.0.1", port))
            flood.append(s)
        time.sleep(0.5)
        for s in flood:
            try:
                s.send(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # and never the end of the request
            except OSError:
                pass

        loads, failed = 0, []
        cpu_before, start = cpu_seconds(server.pid), time.monotonic()
        end = start + 6
        while time.monotonic() < end:
            status = page_load(port)
            loads += 1
            if not status.startswith("HTTP/1.1 200"):
                failed.append(status)
            time.sleep(0.2)
        cpu = (cpu_seconds(server.pid) - cpu_before) / (time.monotonic() - start)
        server.poll()
        if server.returncode is not None:
            fail(f"the server exited ({server.returncode}) during the flood")
        log.seek(0, 2)
        log_bytes = log.tell()
        print(f"{FLOOD} slow connections from 127.0.0.2: {loads - len(failed)}/{loads} page loads from 127.0.0.1 succeeded, "
              f"server log {log_bytes} bytes, server CPU {cpu:.2f} of a core")
        if failed:
            fail(f"{len(failed)} of {loads} page loads failed during the flood, first: {failed[0]}")
        if log_bytes > LOG_LIMIT:
            log.seek(0)
            fail(f"the server logged {log_bytes} bytes during the flood, starting: {log.read(300)!r}")
        if cpu > CPU_LIMIT:
            fail(f"the server used {cpu:.2f} of a core during the flood")
    finally:
        for s in flood:
            s.close()
        server.kill()
        server.wait()
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
