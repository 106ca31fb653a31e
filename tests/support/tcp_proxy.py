"""A TCP proxy for tests of bad links: it forwards every connection to one upstream address, delaying each chunk by
``delay`` ± ``jitter`` seconds in both directions (in order: a chunk never overtakes the one before it), and on
SIGUSR1 cuts every connection (reset, as a dropped NAT entry or a crashed middlebox would) and refuses new ones for
``cut`` seconds. A process of its own (``python -m tests.support.tcp_proxy``), so that the test's own threads never
slow it down; it prints ``listening`` once it accepts connections.

(toxiproxy does the same and more, but needs a Go build; this machine's kernel has no ``netem``.)
"""

from __future__ import annotations

import argparse
import asyncio
import random
import signal
import socket
import struct
import sys
import time

CHUNK = 65536


class Proxy:
    def __init__(self, upstream: tuple[str, int], delay: float, jitter: float, cut: float, seed: int):
        self.upstream, self.delay, self.jitter, self.cut = upstream, delay, jitter, cut
        self.random = random.Random(seed)
        self.cut_until = 0.0
        self.writers: set[asyncio.StreamWriter] = set()

    def lag(self) -> float:
        return max(0.0, self.delay + self.random.uniform(-self.jitter, self.jitter))

    async def serve(self, host: str, port: int) -> None:
        server = await asyncio.start_server(self.accept, host, port)
        asyncio.get_running_loop().add_signal_handler(signal.SIGUSR1, self.cut_now)
        print("listening", flush=True)
        async with server:
            await server.serve_forever()

    def cut_now(self) -> None:
        self.cut_until = time.monotonic() + self.cut
        print(f"cut for {self.cut:g} s ({len(self.writers) // 2} connection(s))", flush=True)
        for writer in list(self.writers):
            _reset(writer)

    async def accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if time.monotonic() < self.cut_until:
            _reset(writer)
            return
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.upstream)
        except OSError:
            _reset(writer)
            return
        self.writers |= {writer, up_writer}
        try:
            await asyncio.gather(self.pump(reader, up_writer), self.pump(up_reader, writer))
        finally:
            for w in (writer, up_writer):
                self.writers.discard(w)
                w.close()

    async def pump(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        """Read chunks as they come and write each one when its delay is over, in order."""
        queue: asyncio.Queue = asyncio.Queue()

        async def deliver() -> None:
            while (item := await queue.get()) is not None:
                due, data = item
                await asyncio.sleep(max(0.0, due - time.monotonic()))
                writer.write(data)
                await writer.drain()
            writer.close()

        delivering = asyncio.create_task(deliver())
        last_due = 0.0
        try:
            while data := await reader.read(CHUNK):
                last_due = max(last_due, time.monotonic() + self.lag())
                queue.put_nowait((last_due, data))
        except (ConnectionError, OSError):
            pass
        finally:
            queue.put_nowait(None)
            try:
                await delivering
            except (ConnectionError, OSError):
                pass


def _reset(writer: asyncio.StreamWriter) -> None:
    """Close with a reset (SO_LINGER 0): the peer sees its connection broken at once, not a clean end."""
    sock = writer.get_extra_info("socket")
    if sock is not None:
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        except OSError:
            pass
    writer.transport.abort()


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tcp_proxy")
    parser.add_argument("--listen", required=True, help="HOST:PORT")
    parser.add_argument("--to", required=True, help="HOST:PORT of the upstream")
    parser.add_argument("--delay-ms", type=float, default=0.0)
    parser.add_argument("--jitter-ms", type=float, default=0.0)
    parser.add_argument("--cut-s", type=float, default=3.0, help="how long a cut (SIGUSR1) refuses connections")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    proxy = Proxy(_address(args.to), args.delay_ms / 1e3, args.jitter_ms / 1e3, args.cut_s, args.seed)
    try:
        asyncio.run(proxy.serve(*_address(args.listen)))
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
