# SPDX-License-Identifier: MIT
"""A WebSocket client in the standard library, enough to read the viewer's messages (RFC 6455)."""
import base64
import json
import os
import socket
import struct


class Socket:
    def __init__(self, host, port, path="/", origin=None, protocol="animera-viewer", timeout=10.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        lines = [f"GET {path} HTTP/1.1", f"Host: {host}:{port}", "Upgrade: websocket", "Connection: Upgrade",
                 f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
        if protocol:
            lines.append(f"Sec-WebSocket-Protocol: {protocol}")
        if origin:
            lines.append(f"Origin: {origin}")
        self.sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        self.buffer = b""
        while b"\r\n\r\n" not in self.buffer:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            self.buffer += chunk
        head, self.buffer = self.buffer.split(b"\r\n\r\n", 1)
        self.status = head.split(b"\r\n", 1)[0].decode()
        if " 101 " not in self.status:
            raise ConnectionError("refused: " + self.status)

    def _read(self, n):
        while len(self.buffer) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("closed")
            self.buffer += chunk
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def message(self):
        """The next whole text message, decoded as JSON."""
        payload = b""
        while True:
            b0, b1 = self._read(2)
            length = b1 & 0x7F
            if length == 126:
                length = struct.unpack(">H", self._read(2))[0]
            elif length == 127:
                length = struct.unpack(">Q", self._read(8))[0]
            if b1 & 0x80:
                raise ValueError("a server must not mask its frames")
            data = self._read(length)
            opcode = b0 & 0x0F
            if opcode == 8:
                raise ConnectionError("closed by the server")
            if opcode in (9, 10):
                continue
            payload += data
            if b0 & 0x80:
                return json.loads(payload.decode())

    def send(self, value):
        """Sends one text message of `value` as JSON, masked as a client must."""
        data = json.dumps(value).encode()
        mask = os.urandom(4)
        n = len(data)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else
                                bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536 else
                                bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def next(self, kind):
        while True:
            m = self.message()
            if m["type"] == kind:
                return m

    def close(self):
        self.sock.close()
