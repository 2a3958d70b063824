"""The RSI socket's receive buffer: asked for, and what the kernel granted reported."""

import asyncio
import socket

import uvloop

from fvs_rsi.service.udp import RSI_RCVBUF_BYTES, enlarge_receive_buffer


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
