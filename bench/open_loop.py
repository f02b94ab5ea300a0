#!/usr/bin/env python3
"""Open-loop load: POSTs a file at a fixed rate, each request on a new connection, whatever
the answers take (a closed-loop tool such as wrk slows down with the server and never
overloads it). Prints the counts by status and the latency percentiles of 200s and 503s, and
the share of 503s that carried Retry-After.
Usage: bench/open_loop.py PORT PATH FILE RATE SECONDS
"""
import socket
import sys
import threading
import time
from collections import Counter

port, path, file, rate, seconds = int(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5])
body = open(file, "rb").read()
request = (f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n"
           f"Connection: close\r\nContent-Length: {len(body)}\r\n\r\n").encode() + body
results = []
lock = threading.Lock()


def one():
    start = time.time()
    code, retry_after = -1, False
    try:
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(request)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
        s.close()
        head = reply.split(b"\r\n\r\n", 1)[0]
        code = int(head.split(b" ")[1]) if reply else 0
        retry_after = b"\r\nRetry-After:" in head
    except OSError:
        pass
    with lock:
        results.append((code, (time.time() - start) * 1000, retry_after))


threads = []
begin = time.time()
sent = 0
while time.time() - begin < seconds:
    delay = begin + sent / rate - time.time()
    if delay > 0:
        time.sleep(delay)
    thread = threading.Thread(target=one)
    thread.start()
    threads.append(thread)
    sent += 1
offered_s = time.time() - begin
for thread in threads:
    thread.join()
counts = Counter(code for code, _, _ in results)
print(f"   offered {sent} requests in {offered_s:.1f} s ({sent / offered_s:.0f}/s); answers: "
      + ", ".join(f"{code}: {n}" for code, n in sorted(counts.items())))
print(f"   served {counts[200] / offered_s:.0f} matches/s while overloaded")
for status in (200, 503):
    times = sorted(ms for code, ms, _ in results if code == status)
    if times:
        pick = lambda q: times[min(len(times) - 1, int(len(times) * q))]
        print(f"   {status} latency ms: p50 {pick(0.5):.1f}  p90 {pick(0.9):.1f}  p99 {pick(0.99):.1f}  max {times[-1]:.1f}")
refused = [ra for code, _, ra in results if code == 503]
if refused:
    print(f"   503s with Retry-After: {sum(refused)} of {len(refused)}")
