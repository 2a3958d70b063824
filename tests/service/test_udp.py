"""The RSI socket's edge: the receive buffer asked for (what the kernel granted reported), and
the waiter the runner's once-a-second work waits on."""

import asyncio
import contextlib
import gc
import socket

import uvloop

from fvs_rsi.service.core import ServiceCore
from fvs_rsi.service.cycle_timing import CycleTiming
from fvs_rsi.service.events import CycleRecord
from fvs_rsi.service.runner import GcWatch
from fvs_rsi.service.udp import RSI_RCVBUF_BYTES, RsiDatagramProtocol, enlarge_receive_buffer

ROB = (
    b'<Rob Type="KUKA"><RIst X="1400.0" Y="0.0" Z="1200.0" A="0.0" B="0.0" C="0.0"/>'
    b'<Delay D="0"/><IPOC>104</IPOC></Rob>'
)


def test_the_receive_buffer_grows_to_what_the_kernel_grants() -> None:
    async def granted() -> tuple[int | None, int]:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            asyncio.DatagramProtocol, local_addr=("127.0.0.1", 0)
        )
        try:
            sock = transport.get_extra_info("socket")
            before = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
            return enlarge_receive_buffer(transport, RSI_RCVBUF_BYTES), before
        finally:
            transport.close()

    after, before = uvloop.run(granted())
    assert after is not None and after >= before
    with open("/proc/sys/net/core/rmem_max") as f:
        cap = int(f.read())
    # Linux doubles the request (bookkeeping), capped at rmem_max unless root forces it.
    assert after == 2 * min(RSI_RCVBUF_BYTES, cap)


def test_a_transport_without_a_socket_is_left_alone() -> None:
    class NoSocket(asyncio.BaseTransport):
        def get_extra_info(self, name, default=None):
            return default

    assert enlarge_receive_buffer(NoSocket(), RSI_RCVBUF_BYTES) is None


def test_the_answer_waiter_is_resolved_once_the_answer_is_out() -> None:
    async def scenario() -> tuple[bool, bytes]:
        loop = asyncio.get_running_loop()
        transport, protocol = await loop.create_datagram_endpoint(
            lambda: RsiDatagramProtocol(ServiceCore(), None, ["127.0.0.1"]),
            local_addr=("127.0.0.1", 0),
        )
        robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        robot.setblocking(False)
        try:
            waiter = loop.create_future()
            protocol.answer_waiter = waiter
            robot.sendto(ROB, transport.get_extra_info("sockname"))
            await asyncio.wait_for(waiter, 2.0)
            answer = robot.recv(4096)  # already there when the waiter is resolved
            return waiter.done() and not waiter.cancelled(), answer
        finally:
            robot.close()
            transport.close()

    resolved, answer = uvloop.run(scenario())
    assert resolved and b"<IPOC>104</IPOC>" in answer


class KeepingSink:
    """A record sink that keeps 30 new lists a record: a collection falls due (threshold 20)
    inside every packet's answer, whatever state the heap of this test process is in."""

    def __init__(self) -> None:
        self.kept: list[list[list[CycleRecord]]] = []

    def append(self, record: CycleRecord) -> None:
        self.kept.append([[record] for _ in range(30)])


def test_no_garbage_collection_runs_between_a_packet_and_its_answer() -> None:
    """A collection that falls due while the core computes runs once the answer is out: the
    timing ring's gc spans (gc.callbacks, as serve --timing-dump has them) never start between
    a packet's receive and its send."""
    timing = CycleTiming(capacity=1000)
    watch = GcWatch(timing=timing)
    sink = KeepingSink()

    async def scenario() -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: RsiDatagramProtocol(
                ServiceCore(records=sink), None, ["127.0.0.1"], timing=timing
            ),
            local_addr=("127.0.0.1", 0),
        )
        robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        robot.setblocking(False)
        try:
            addr = transport.get_extra_info("sockname")
            for k in range(300):
                robot.sendto(ROB.replace(b"104", str(104 + 4 * k).encode()), addr)
                for _ in range(200):  # the answer, before the next packet (as the robot does)
                    await asyncio.sleep(0.001)
                    with contextlib.suppress(BlockingIOError):
                        robot.recv(4096)
                        break
        finally:
            robot.close()
            transport.close()

    threshold = gc.get_threshold()
    gc.callbacks.append(watch)
    gc.set_threshold(20)
    try:
        uvloop.run(scenario())
    finally:
        gc.set_threshold(*threshold)
        gc.callbacks.remove(watch)
    rows = timing.rows()
    assert len(rows) == 300 and len(sink.kept) == 300
    spans = [start for kind, start, _ in timing.spans() if kind == "gc"]
    assert len(spans) >= 300  # one fell due in every packet's answer, at least
    inside = [k for k, received, _, _, sent, _ in rows for t in spans if received <= t < sent]
    assert inside == []
