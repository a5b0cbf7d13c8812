"""Start, watch and stop OS processes: used by the demo, the conformance kit and the tests.

Every process is started in its own process group with its output in a log file, waited
for by polling a condition against a deadline (never a fixed sleep), and stopped by SIGTERM,
then SIGKILL after a grace period, so nothing is left behind.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path


def _interrupt(_signum, _frame) -> None:
    raise KeyboardInterrupt


@contextmanager
def sigterm_as_interrupt():
    """Inside, SIGTERM raises KeyboardInterrupt, as Ctrl-C does: a tool that started processes
    (the demo, the conformance kit) then stops them all in its ``finally`` instead of dying
    and leaving them running (measured: a timed-out kit left its world, router and gesturer)."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def anchoring_command(*args: str) -> list[str]:
    """``anchoring ARGS`` run with this interpreter (no reliance on PATH)."""
    return [sys.executable, "-m", "anchoring.cli", *args]


WARM_MODULES: tuple[str, ...] = (
    "anchoring.cli",
    "protocol.router",
    "protocol.zenoh_bus",
    "recordings.recorder_node",
    "recordings.cli",
    "world_sim.node",
    "world_sim.sim",
    "agents.gesturer.node",
    "agents.gesturer.perception.detector",
    "agents.observer.node",
    "agents.observer.activities",
)
"""What a warm launcher imports once, so that the processes it forks start without importing
(pybullet, open3d, OpenCV, scipy, pydantic, zenoh: seconds per process otherwise). Imports
only: none of these opens a session or reads configuration at import time."""


class _Forked:
    """A multiprocessing.Process seen through the part of subprocess.Popen that
    ManagedProcess uses (pid, poll, wait, returncode)."""

    def __init__(self, process) -> None:
        self._process = process
        self.pid = process.pid

    @property
    def returncode(self) -> int | None:
        return self._process.exitcode

    def poll(self) -> int | None:
        return self._process.exitcode

    def wait(self, timeout: float | None = None) -> int:
        self._process.join(timeout)
        if self._process.exitcode is None:
            raise subprocess.TimeoutExpired(f"anchoring process {self.pid}", timeout or 0.0)
        return self._process.exitcode


def _forked_main(args: list[str], log_path: str, env: dict[str, str], cwd: str | None) -> None:
    """The body of a forked ``anchoring ARGS``: its own session and process group, output to
    the log file, the given environment; exits with the command's status."""
    os.setsid()
    if cwd is not None:
        os.chdir(cwd)
    os.environ.update(env)
    devnull = os.open(os.devnull, os.O_RDONLY)
    log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(devnull, 0)
    os.dup2(log, 1)
    os.dup2(log, 2)
    sys.stdin = open(0, closefd=False)  # noqa: SIM115 - the process's own standard streams
    sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115
    sys.argv = ["anchoring", *args]
    from anchoring.cli import main

    try:
        code = main(args)
    except SystemExit as exit_:  # argparse and friends
        code = exit_.code if isinstance(exit_.code, int) else 1
    except BaseException:  # noqa: BLE001 - printed to the log, as an interpreter would
        import traceback

        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    sys.exit(code)


class WarmLauncher:
    """Starts ``anchoring`` commands by forking a server that has imported WARM_MODULES once
    (multiprocessing's forkserver, as a zygote), instead of a fresh interpreter each time.

    The fork happens before the child opens any Zenoh session (DESIGN: sessions are opened
    after a process starts, never inherited through fork). Worth it where many processes
    start: a campaign's worker starts five per session. The first start pays the imports.
    Unavailable in a daemonic process (a Dask worker by default): ``usable()`` says so.
    """

    def __init__(self, modules: Sequence[str] = WARM_MODULES) -> None:
        import multiprocessing

        # A forked child first re-imports its parent's __main__ (multiprocessing's spawn
        # preparation); with ``python -m anchoring.cli`` runpy warns that the module was
        # imported already (the preload did it). Harmless: silenced in the server only
        # (it takes the interpreter's -W options from here when it starts).
        quiet = "ignore::RuntimeWarning:runpy"
        if quiet not in sys.warnoptions:
            sys.warnoptions.append(quiet)
        self._context = multiprocessing.get_context("forkserver")
        self._context.set_forkserver_preload(list(modules))

    @staticmethod
    def usable() -> bool:
        import multiprocessing

        return (
            sys.platform.startswith("linux")
            and not multiprocessing.current_process().daemon
            and "forkserver" in multiprocessing.get_all_start_methods()
        )

    def start(self, args: Sequence[str], log_path: Path, env: dict[str, str], cwd: Path | None) -> _Forked:
        process = self._context.Process(
            target=_forked_main, args=(list(args), str(log_path), dict(env), None if cwd is None else str(cwd))
        )
        process.start()
        return _Forked(process)


ANCHORING_PREFIX = ("-m", "anchoring.cli")


class ManagedProcess:
    """One child process whose combined stdout/stderr goes to ``log_path``.

    With a ``launcher`` an ``anchoring ...`` command (anchoring_command) is forked from a
    warm server instead of started as a new interpreter; anything else is always Popen."""

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        log_path: Path,
        env: dict[str, str] | None = None,
        cwd: Path | None = None,
        launcher: WarmLauncher | None = None,
    ) -> None:
        self.name = name
        self.argv = list(argv)
        self.log_path = log_path
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        if launcher is not None and tuple(self.argv[1:3]) == ANCHORING_PREFIX:
            self.popen = launcher.start(self.argv[3:], log_path, env or {}, cwd)
            return
        self.popen = subprocess.Popen(
            self.argv,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
            start_new_session=True,
            cwd=cwd,
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def output(self) -> str:
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        return self.popen.poll() is None

    def cpu_s(self) -> float | None:
        """CPU time (user + system) the process has used so far, seconds; None where unknown."""
        try:
            fields = Path(f"/proc/{self.popen.pid}/stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def peak_rss_mb(self) -> float | None:
        """The process's peak resident set so far (Linux VmHWM, MiB); None where unknown."""
        try:
            status = Path(f"/proc/{self.popen.pid}/status").read_text()
        except OSError:
            return None
        for line in status.splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
        return None

    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Poll ``condition`` until true; fail with the log tail if the process dies or time runs out."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if not self.alive():
                raise RuntimeError(
                    f"{self.name} exited ({self.popen.returncode}) before {what}:\n{self.output()[-3000:]}"
                )
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name}: no {what} within {timeout_s} s:\n{self.output()[-3000:]}")
            time.sleep(0.02)

    def wait_for_output(self, text: str, timeout_s: float) -> None:
        self.wait_for(lambda: text in self.output(), timeout_s, repr(text))

    def kill(self, sig: int = signal.SIGKILL) -> None:
        """Send ``sig`` to the whole process group (no grace)."""
        if self.alive():
            with suppress(ProcessLookupError):
                os.killpg(self.popen.pid, sig)

    def stop(self, grace_s: float = 10.0) -> int:
        """SIGTERM, wait up to ``grace_s``, then SIGKILL; returns the exit code."""
        if self.alive():
            self.kill(signal.SIGTERM)
            try:
                self.popen.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                self.kill(signal.SIGKILL)
                self.popen.wait()
        else:
            self.popen.wait()
        # a killed leader may leave children in its group
        with suppress(ProcessLookupError, PermissionError):
            os.killpg(self.popen.pid, signal.SIGKILL)
        self._log.close()
        return self.popen.wait()  # reaped above: its exit code at once

    def terminate(self) -> None:
        """SIGTERM to the process group, without waiting (``stop`` waits and reaps)."""
        self.kill(signal.SIGTERM)

    def __enter__(self) -> ManagedProcess:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()


def stop_together(processes: Sequence[ManagedProcess], grace_s: float = 10.0) -> dict[str, int]:
    """SIGTERM to all of ``processes`` at once, then ``stop`` each (waiting up to ``grace_s``
    in all, SIGKILL after): they shut down in parallel rather than one after another.
    Returns each one's exit code by name."""
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + grace_s
    for process in processes:
        # one SIGTERM only: a second one may end a process midway through its shutdown
        with suppress(subprocess.TimeoutExpired):
            process.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
        if process.alive():
            process.kill(signal.SIGKILL)
    return {p.name: p.stop() for p in processes}


def start_router(
    log_dir: Path,
    port: int | None = None,
    timeout_s: float = 20.0,
    attempts: int = 3,
    launcher: WarmLauncher | None = None,
    config: Path | None = None,
) -> tuple[ManagedProcess, str]:
    """An ``anchoring router`` on 127.0.0.1, ready to accept; returns it and its endpoint.
    ``config``: its native Zenoh configuration (authentication and access control, anchoring
    security).

    Without a ``port`` the OS picks a free one; another process (a parallel session of a
    campaign) may take it before the router binds, so a router that exits before it is ready
    is started again on a new port, up to ``attempts`` times."""
    for attempt in range(1, attempts + 1):
        endpoint = f"tcp/127.0.0.1:{port or free_tcp_port()}"
        router = ManagedProcess(
            "router",
            anchoring_command("router", "--listen", endpoint, *(("--config", str(config)) if config else ())),
            log_dir / "router.log",
            launcher=launcher,
        )
        try:
            router.wait_for_output("router ready", timeout_s)
        except RuntimeError:  # exited before it was ready: the port was taken meanwhile
            router.stop()
            if port is not None or attempt == attempts:
                raise
            continue
        except Exception:
            router.stop()
            raise
        return router, endpoint
    raise AssertionError("unreachable")
