#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Known answers for the shared key's tags from implementations we did not write.

XChaCha20-Poly1305 (draft-irtf-cfrg-xchacha-03) is HChaCha20 of the key and the nonce's first 16 bytes,
then ChaCha20-Poly1305 (RFC 8439) under that subkey with the nonce 0000 || nonce[16:24]. HChaCha20 is
written out here from the draft; the AEAD is OpenSSL's, through python3-cryptography. The datagram is
associated data and nothing is encrypted, so the output is the 16-byte authenticator.

With no argument, prints each vector as `name hex`. With a C++ test file as argument, checks that every
vector's tag appears there after its name and fails otherwise (tests/shared_key_test.cc).
"""
import re
import struct
import sys

from cryptography.hazmat.primitives.ciphers.aead import ChaCha20Poly1305


def hchacha20(key: bytes, nonce16: bytes) -> bytes:
    def rotl(v, n):
        return ((v << n) & 0xFFFFFFFF) | (v >> (32 - n))

    def quarter(s, a, b, c, d):
        s[a] = (s[a] + s[b]) & 0xFFFFFFFF; s[d] = rotl(s[d] ^ s[a], 16)
        s[c] = (s[c] + s[d]) & 0xFFFFFFFF; s[b] = rotl(s[b] ^ s[c], 12)
        s[a] = (s[a] + s[b]) & 0xFFFFFFFF; s[d] = rotl(s[d] ^ s[a], 8)
        s[c] = (s[c] + s[d]) & 0xFFFFFFFF; s[b] = rotl(s[b] ^ s[c], 7)

    s = [0x61707865, 0x3320646E, 0x79622D32, 0x6B206574]
    s += list(struct.unpack("<8I", key)) + list(struct.unpack("<4I", nonce16))
    for _ in range(10):
        quarter(s, 0, 4, 8, 12); quarter(s, 1, 5, 9, 13); quarter(s, 2, 6, 10, 14); quarter(s, 3, 7, 11, 15)
        quarter(s, 0, 5, 10, 15); quarter(s, 1, 6, 11, 12); quarter(s, 2, 7, 8, 13); quarter(s, 3, 4, 9, 14)
    return struct.pack("<8I", *(s[0:4] + s[12:16]))


def tag(key: bytes, nonce: bytes, data: bytes) -> bytes:
    subkey = hchacha20(key, nonce[:16])
    return ChaCha20Poly1305(subkey).encrypt(b"\0\0\0\0" + nonce[16:], b"", data)


KEY = bytes(range(32))
NONCE = bytes(range(0x40, 0x58))
VECTORS = {
    "counting100": bytes(range(100)),
    "empty": b"",
    "frame2512": bytes((i * 7) & 0xFF for i in range(2512)),
}


def main() -> int:
    # The draft's own example first (A.3.1), so this script's HChaCha20 is checked before it is trusted.
    draft_key = bytes(range(0x80, 0xA0))
    draft_nonce = bytes(range(0x40, 0x58))
    draft_ad = bytes.fromhex("50515253c0c1c2c3c4c5c6c7")
    draft_pt = b"Ladies and Gentlemen of the class of '99: If I could offer you only one tip for the future, sunscreen would be it."
    out = ChaCha20Poly1305(hchacha20(draft_key, draft_nonce[:16])).encrypt(b"\0\0\0\0" + draft_nonce[16:], draft_pt, draft_ad)
    if out[-16:].hex() != "c0875924c1c7987947deafd8780acf49":
        print("HChaCha20 does not reproduce the draft's test vector", file=sys.stderr)
        return 1
    answers = {name: tag(KEY, NONCE, data).hex() for name, data in VECTORS.items()}
    if len(sys.argv) == 1:
        for name, answer in answers.items():
            print(name, answer)
        return 0
    source = open(sys.argv[1]).read()
    failed = 0
    for name, answer in answers.items():
        if not re.search(r'"%s".*?"%s"' % (name, answer), source, re.S):
            print(f"{sys.argv[1]}: vector {name}: expected tag {answer} is not in the test", file=sys.stderr)
            failed = 1
    return failed


if __name__ == "__main__":
    sys.exit(main())
