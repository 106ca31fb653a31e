"""The launcher's side of the agent template (``swarm template``, swarm.agents.template): start it, ask it to fork
agents, and hold each forked agent as a child of ours. While a template runs, this process is a child subreaper, so
the agents it forks are adopted by us: we reap them and read their exit codes, as with a ``subprocess.Popen``.
"""

from __future__ import annotations

import ctypes
import json
import os
import select
import signal
import socket
import subprocess
import time
from collections.abc import Callable

from swarm.log import say
from swarm.process.children import LINUX, prctl, spawn_child, stop_all

__all__ = ["AgentTemplate", "ForkedChild", "start_agents"]

PR_SET_CHILD_SUBREAPER, PR_GET_CHILD_SUBREAPER = 36, 37


class ForkedChild:
    """An agent forked by the agent template and adopted by this process (a child subreaper): our own child, so
    we wait for it and read its exit code, as with a ``subprocess.Popen`` (the part of its interface used here)."""

    def __init__(self, pid: int, args: list[str]):
        self.pid, self.args = pid, args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # not ours (cannot happen once adopted): nothing to wait for
                self.returncode = -1
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        delay = 0.0005
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(delay)
            delay = min(delay * 2, 0.02)
        return self.returncode

    def send_signal(self, signum: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class AgentTemplate:
    """``swarm template``: a child that has imported what agents need except Zenoh and forks agents on request
    (swarm.agents.template). This process becomes a child subreaper for its lifetime, so the forked agents are its
    own children; :meth:`close` ends the template and gives the subreaper setting back."""

    def __init__(self, python: list[str], stderr: int | None = None):
        """``stderr``: where the template's and its agents' log lines go (default: ours)."""
        if not LINUX:
            raise OSError("forking agents from a template needs Linux (PR_SET_CHILD_SUBREAPER, PR_SET_PDEATHSIG)")
        was = ctypes.c_int(0)
        prctl(PR_GET_CHILD_SUBREAPER, ctypes.byref(was))
        self._was_subreaper = was.value
        if prctl(PR_SET_CHILD_SUBREAPER, 1) != 0:
            raise OSError(ctypes.get_errno(), "PR_SET_CHILD_SUBREAPER failed")
        ours, theirs = socket.socketpair()
        self._socket, self._buffer = ours, b""
        try:
            self.process = spawn_child(
                python + ["template", "--control-fd", str(theirs.fileno())], pass_fds=(theirs.fileno(),), stderr=stderr
            )
        except BaseException:
            ours.close()
            self._restore()
            raise
        finally:
            theirs.close()

    def spawn(
        self, argvs: list[list[str]], timeout: float = 60.0, logs: list[str] | None = None
    ) -> list[ForkedChild | None]:
        """Fork one agent running ``swarm <argv>`` for each of ``argvs``; the requests go out at once (the template
        forks while its first children start). ``timeout``: how long the template may take to answer them all (its
        first answer waits for its imports). One entry per argv: the agent, or None where the template could not
        fork it (its reason in ``self.refusals``). Every answer is read, so no forked agent goes untracked.
        ``logs``: a file per agent for its output (default: the template's, which is ours). Raises OSError when
        the template stops answering (the agents answered so far are in ``self.forked``; one that did not answer in
        time is killed first, so that the agents it forked and never answered for do not start)."""
        self.forked: list[ForkedChild | None] = []
        self.refusals: list[str] = []
        requests = [{"argv": argv} | ({"log": logs[k]} if logs else {}) for k, argv in enumerate(argvs)]
        self._socket.sendall(b"".join(json.dumps(request).encode() + b"\n" for request in requests))
        deadline = time.monotonic() + timeout
        for argv in argvs:
            while b"\n" not in self._buffer:
                left = deadline - time.monotonic()
                ready = select.select([self._socket], [], [], left)[0] if left > 0 else []
                if not ready:
                    # the launcher starts the rest itself: the agents forked but not answered for must never run
                    # beside those (the template's death withholds their release)
                    self._kill()
                    raise OSError(f"the agent template did not answer within {timeout:g} s")
                chunk = self._socket.recv(65536)
                if not chunk:
                    raise OSError(f"the agent template exited (code {self.process.poll()})")
                self._buffer += chunk
            line, _, self._buffer = self._buffer.partition(b"\n")
            answer = None
            try:
                answer = json.loads(line)
                self.forked.append(ForkedChild(int(answer["pid"]), argv))
            except (ValueError, TypeError, KeyError):
                reason = answer.get("error") if isinstance(answer, dict) else None
                self.refusals.append(f"the agent template could not fork an agent: {reason or line[:200]!r}")
                self.forked.append(None)
        return self.forked

    def _kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)

    def close(self) -> None:
        """No more agents: the template leaves (the agents it forked are ours and go on)."""
        self._socket.close()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            stop_all([self.process], grace=1.0)
        self._restore()

    def _restore(self) -> None:
        prctl(PR_SET_CHILD_SUBREAPER, self._was_subreaper)


def start_agents(
    template: AgentTemplate | None,
    python: list[str],
    argvs: dict[str, list[str]],
    started: Callable[[str, ForkedChild | subprocess.Popen], None],
    *,
    tag: str,
    logs: dict[str, str] | None = None,
    stderr: int | None = None,
) -> None:
    """Each robot's agent, ``swarm <argv>``: forked from ``template``, or started on its own where the template
    cannot fork it (or there is none); ``started(robot, process)`` as soon as each is known, so that a caller
    stopping everything after a failure stops these too. ``logs``: robot -> a file for that agent's output;
    ``stderr``: where the output of the agents started on their own goes otherwise; ``tag``: our log lines'."""
    forked: set[str] = set()
    if template is not None:
        try:
            children = template.spawn(list(argvs.values()), logs=None if logs is None else [logs[r] for r in argvs])
        except OSError as exc:
            say(f"[{tag}] {exc}: starting the remaining agents on their own")
            children = template.forked
        for refusal in template.refusals:
            say(f"[{tag}] {refusal}: starting that agent on its own")
        for robot, child in zip(argvs, children):
            if child is not None:
                forked.add(robot)
                started(robot, child)
    for robot, argv in argvs.items():
        if robot in forked:
            continue
        if logs is None:
            started(robot, spawn_child(python + argv, stderr=stderr))
            continue
        with open(logs[robot], "a") as out:
            started(robot, spawn_child(python + argv, stdout=out, stderr=out))
