"""Network faults between the agents and the router, for the fault tests: a network namespace
joined to this one by a veth pair, random packet loss on its end with iptables, and a
userspace relay that delays every byte (this kernel has no netem, so no ``tc qdisc netem``).

The agents run inside the namespace (``ip netns exec NS ...``) and connect to the relay on the
host's end of the veth pair; the relay forwards to the router on loopback after the delay, in
both directions. Everything here is undone by ``close`` (the namespace, the veth pair with it,
the relay's thread), which the tests call from fixtures, so a failing test leaves nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass, field


def _run(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, capture_output=True, text=True, timeout=30, check=False)


def unavailable() -> str | None:
    """Why namespaces with iptables cannot be used here (None when they can): checked by
    doing it, as the tests will (root, ``ip netns add``, iptables' statistic match)."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    for tool in ("ip", "iptables"):
        if shutil.which(tool) is None:
            return f"no {tool} on this machine (apt-get install {'iproute2' if tool == 'ip' else tool})"
    name = f"anc-probe-{os.getpid()}"
    added = _run("ip", "netns", "add", name)
    if added.returncode != 0:
        return f"ip netns add failed: {added.stderr.strip()}"
    try:
        rule = _run(
            "ip", "netns", "exec", name, "iptables", "-A", "INPUT", "-m", "statistic",
            "--mode", "random", "--probability", "0.1", "-j", "DROP",
        )  # fmt: skip
        if rule.returncode != 0:
            return f"iptables -m statistic failed in a namespace: {rule.stderr.strip()}"
    finally:
        _run("ip", "netns", "del", name)
    return None


class DelayRelay:
    """A TCP relay on ``listen``, forwarding to ``target`` with ``delay_s`` added to every byte
    in each direction (order and throughput kept: each chunk waits in a queue until its time).
    Runs its own asyncio loop on a daemon thread; ``close`` stops it and its connections."""

    def __init__(self, listen: tuple[str, int], target: tuple[str, int], delay_s: float) -> None:
        self.listen, self.target, self.delay_s = listen, target, delay_s
        self.connections = 0
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._server: asyncio.Server | None = None
        self._thread = threading.Thread(target=self._run, name="delay-relay", daemon=True)
        self._thread.start()
        if not self._ready.wait(10.0):
            raise RuntimeError("the relay did not start")

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._server = self._loop.run_until_complete(asyncio.start_server(self._accept, *self.listen))
        self._ready.set()
        self._loop.run_forever()

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.target)
        except OSError:
            writer.close()
            return
        await asyncio.gather(self._pipe(reader, up_writer), self._pipe(up_reader, writer), return_exceptions=True)

    async def _pipe(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

        async def deliver() -> None:
            while True:
                due, chunk = await queue.get()
                if not chunk:
                    break
                if (wait_s := due - time.monotonic()) > 0:
                    await asyncio.sleep(wait_s)  # the delay being injected, not a wait for a condition
                writer.write(chunk)
                await writer.drain()

        delivering = asyncio.ensure_future(deliver())
        try:
            while chunk := await reader.read(65536):
                queue.put_nowait((time.monotonic() + self.delay_s, chunk))
        except OSError:
            pass
        finally:
            queue.put_nowait((0.0, b""))
            with contextlib.suppress(Exception):  # the other side may be gone already
                await delivering
            writer.close()

    def close(self) -> None:
        def stop() -> None:
            if self._server is not None:
                self._server.close()
            for task in asyncio.all_tasks(self._loop):
                task.cancel()
            self._loop.stop()

        self._loop.call_soon_threadsafe(stop)
        self._thread.join(10.0)


@dataclass
class Namespace:
    """A network namespace ``name`` with the veth end ``10.213.{net}.2``; this namespace's end
    is ``host_ip`` (``10.213.{net}.1``). ``lose(p)`` drops each packet in and out of the
    namespace with probability p (iptables' statistic match on its veth end)."""

    name: str
    net: int
    created: list[str] = field(default_factory=list)

    @property
    def host_ip(self) -> str:
        return f"10.213.{self.net}.1"

    @property
    def inner_ip(self) -> str:
        return f"10.213.{self.net}.2"

    @property
    def host_link(self) -> str:
        return f"anc{self.net}h"

    @property
    def inner_link(self) -> str:
        return f"anc{self.net}n"

    def exec_prefix(self) -> list[str]:
        return ["ip", "netns", "exec", self.name]

    def _must(self, *argv: str) -> None:
        done = _run(*argv)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)}: {done.stderr.strip()}")

    def create(self) -> Namespace:
        self._must("ip", "netns", "add", self.name)
        self.created.append("netns")
        self._must("ip", "link", "add", self.host_link, "type", "veth", "peer", "name", self.inner_link)
        self.created.append("veth")
        self._must("ip", "link", "set", self.inner_link, "netns", self.name)
        self._must("ip", "addr", "add", f"{self.host_ip}/24", "dev", self.host_link)
        self._must("ip", "link", "set", self.host_link, "up")
        inside = self.exec_prefix()
        self._must(*inside, "ip", "addr", "add", f"{self.inner_ip}/24", "dev", self.inner_link)
        self._must(*inside, "ip", "link", "set", self.inner_link, "up")
        self._must(*inside, "ip", "link", "set", "lo", "up")
        return self

    def lose(self, probability: float) -> None:
        for chain, flag in (("INPUT", "-i"), ("OUTPUT", "-o")):
            self._must(
                *self.exec_prefix(), "iptables", "-A", chain, flag, self.inner_link, "-m", "statistic",
                "--mode", "random", "--probability", f"{probability:g}", "-j", "DROP",
            )  # fmt: skip

    def dropped_packets(self) -> int:
        """Packets the loss rules dropped so far (iptables' counters)."""
        listing = _run(*self.exec_prefix(), "iptables", "-L", "-v", "-n", "-x").stdout
        return sum(int(line.split()[0]) for line in listing.splitlines() if "statistic" in line)

    def close(self) -> None:
        """Deleting the namespace deletes its veth end, and with it the pair."""
        if "netns" in self.created:
            _run("ip", "netns", "del", self.name)
        if "veth" in self.created:
            _run("ip", "link", "del", self.host_link)  # already gone with the namespace, normally
        self.created.clear()
