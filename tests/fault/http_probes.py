#!/usr/bin/env python3
"""Malformed and hostile HTTP requests against a running posedb server, one connection each.

Prints one row per probe (what was sent, what came back) and exits 1 when a probe is not
refused as expected or a second response shows that a smuggled request was answered.
Usage: tests/fault/http_probes.py PORT   (start the server with --max-upload-mb 1; a camera
"cell-3" need not exist: the firewall answers before the route does)
"""
import socket
import sys

PORT = int(sys.argv[1])


def exchange(data, wait=1.0):
    s = socket.create_connection(("127.0.0.1", PORT))
    s.sendall(data)
    s.settimeout(wait)
    out = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
    except (socket.timeout, ConnectionResetError):
        pass
    s.close()
    return out


CHUNK = b"10000\r\n" + b"a" * 65536 + b"\r\n"
RANGES = b",".join(b"%d-%d" % (i, i) for i in range(2000))
PROBES = [
    # name, request, statuses accepted as a correct refusal
    ("smuggling: Content-Length with Transfer-Encoding",
     b"POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 4\r\nTransfer-Encoding: chunked\r\n\r\n"
     b"0\r\n\r\nGET /v1/keys HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
    ("smuggling: two Content-Lengths",
     b"POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nContent-Length: 30\r\n\r\n{}", {400}),
    ("smuggling: a coding before chunked",
     b"POST /v1/models HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n", {501}),
    ("smuggling: an unread body on a bodiless request",
     b"GET /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 26\r\n\r\nGET /v1/keys HTTP/1.1\r\n\r\n", {400}),
    ("smuggling: signed Content-Length",
     b"POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n", {400}),
    ("oversized chunked upload (3 MiB over a 1 MiB limit)",
     b"POST /v1/models HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n" + CHUNK * 48 + b"0\r\n\r\n",
     {413}),
    ("chunked body where a length is needed",
     b"POST /v1/keys HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n", {411}),
    ("Content-Length of 10^20",
     b"POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999\r\n\r\n", {413}),
    ("gzip bomb as an upload",
     b"POST /v1/models HTTP/1.1\r\nHost: x\r\nContent-Encoding: gzip\r\nContent-Length: 20\r\n\r\n"
     b"\x1f\x8b" + b"\0" * 18, {415}),
    ("gzip bomb as a camera frame",
     b"POST /v1/match?camera=cell-3 HTTP/1.1\r\nHost: x\r\nContent-Encoding: gzip\r\nContent-Length: 20\r\n\r\n"
     b"\x1f\x8b" + b"\0" * 18, {415}),
    ("CR injected into a header",
     b"GET /healthz HTTP/1.1\r\nHost: x\rX-Injected: 1\r\n\r\n", {400}),
    ("NUL in the path", b"GET /v1/models/\0x HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
    ("Range: bytes=0-10", b"GET /openapi.yaml HTTP/1.1\r\nHost: x\r\nRange: bytes=0-10\r\n\r\n", {416}),
    ("Range with 2,000 parts (17 KiB)",
     b"GET /v1/models HTTP/1.1\r\nHost: x\r\nRange: bytes=" + RANGES + b"\r\n\r\n", {400, 416, 431}),
    ("request target of 9 KiB", b"GET /" + b"a" * 9000 + b" HTTP/1.1\r\nHost: x\r\n\r\n", {414}),
    ("100 header fields",
     b"GET /healthz HTTP/1.1\r\n" + b"".join(b"X-%d: 1\r\n" % i for i in range(100)) + b"\r\n", {431}),
    ("one header of 20 KiB", b"GET /healthz HTTP/1.1\r\nX-Big: " + b"a" * 20000 + b"\r\n\r\n", {400, 431}),
    ("unknown method", b"PROPFIND /v1/models HTTP/1.1\r\nHost: x\r\n\r\n", {400, 405}),
    ("HTTP/0.9 request line", b"GET /healthz\r\n\r\n", {400}),
    ("path traversal", b"GET /../../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n", {400, 404}),
]

failures = 0
print(f"| probe | bytes sent | answer |\n| --- | ---: | --- |")
for name, request, expected in PROBES:
    reply = exchange(request)
    statuses = [line.decode("latin1") for line in reply.split(b"\r\n") if line.startswith(b"HTTP/1.")]
    code = int(statuses[0].split()[1]) if statuses else 0
    ok = code in expected and len(statuses) == 1
    failures += not ok
    answer = statuses[0][9:] if statuses else "no answer"
    extra = "" if len(statuses) <= 1 else f" + {len(statuses) - 1} more (smuggled!)"
    print(f"| {name} | {len(request):,} | {answer}{extra}{'' if ok else '  **UNEXPECTED**'} |")
health = exchange(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
alive = health.startswith(b"HTTP/1.1 200")
print(f"\nserver alive afterwards: {'yes' if alive else 'NO'}; unexpected answers: {failures}")
sys.exit(0 if failures == 0 and alive else 1)
