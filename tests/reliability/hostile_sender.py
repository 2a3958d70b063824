"""A hostile peer on the robot's own address: ``python -m tests.reliability.hostile_sender PORT
SECONDS RATE_HZ`` sends the hostile payloads of tests/protocol/test_rob.py round-robin to
127.0.0.1:PORT at RATE_HZ for SECONDS, then prints how many of each it sent as one JSON line.
Only payloads that fit a UDP datagram (<= 65,507 bytes) are sent."""

from __future__ import annotations

import json
import socket
import sys
import time
from collections import Counter

from tests.protocol.samples import HOSTILE

UDP_MAX = 65507


def payloads() -> dict[str, bytes]:
    return {name: data for name, (data, _, _) in HOSTILE.items() if len(data) <= UDP_MAX}


def main(port: int, seconds: float, rate_hz: float) -> None:
    items = list(payloads().items())
    sent: Counter[str] = Counter()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setblocking(False)
        period = 1.0 / rate_hz
        t0 = time.monotonic()
        k = 0
        while True:
            due = t0 + k * period
            if due - t0 > seconds:
                break
            time.sleep(max(0.0, due - time.monotonic()))
            name, data = items[k % len(items)]
            try:
                sock.sendto(data, ("127.0.0.1", port))
                sent[name] += 1
            except BlockingIOError:
                sent["(send buffer full)"] += 1
            try:  # drain the zero answers the service sends back for payloads with an IPOC
                while sock.recv(65536):
                    pass
            except BlockingIOError:
                pass
            k += 1
    print(json.dumps(dict(sent)), flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
