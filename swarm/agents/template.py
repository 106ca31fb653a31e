"""The agent template (``swarm template``, started by ``swarm run`` and ``swarm perf tick``): one process that imports
everything an agent needs except Zenoh — numpy, msgspec, the protocol, the planners, the compiled SOMA kernel
(numba) — and then forks one agent per request from itself. A forked agent starts with all of that loaded
(and shares its pages with its siblings), imports Zenoh, and runs ``swarm agent`` as a freshly started one would.

Fork is safe here because Zenoh is never imported in this process (``prepare`` checks): Zenoh's runtime threads
and sessions do not survive a fork, so each child opens its own after it.

Process tree: each agent is forked through a short-lived intermediate that exits at once, so the agent is adopted
by the launcher (which made itself a child subreaper, ``swarm.process.template_client``) and is the launcher's own
child, as a subprocess would be: the launcher waits for it and reads its exit code. Once adopted, the agent asks to
receive SIGTERM when the launcher dies (``PR_SET_PDEATHSIG``) and exits at once if the launcher is already gone, so no
agent outlives it, whatever kills it.

Start-up: the agents of one batch of requests hold still until the template has forked them all and told the
launcher their pids (a gate: a pipe whose write end only the template keeps; it then writes one byte for each agent
answered). Measured at 100 agents on 2 cores: without it the agents already forked, each runnable and starting up,
starved the template, whose forks then took 20-60 ms each instead of 4 (100 forks 2.1 s, the agents started one at
a time). An agent that gets no byte (the template went away before answering for it) exits instead of running
beside the one the launcher then starts on its own for the same robot.

Requests and answers are JSON lines on a socket the launcher passes as a file descriptor:
``{"argv": ["agent", ...]}`` → ``{"pid": 1234}`` (or ``{"error": "..."}``).
"""

from __future__ import annotations

import gc
import importlib
import json
import os
import select
import signal
import socket
import sys
import traceback
from collections.abc import Callable

from swarm.process.children import die_with_parent

__all__ = ["prepare", "serve"]

IDLE_TIMEOUT = 600.0  # a template nobody asks anything of for this long leaves
ADOPTION_TIMEOUT = 5.0  # seconds an agent waits for its intermediate to exit (it exits at once)
# seconds an agent waits for its batch to be forked and answered (milliseconds; longer than the launcher waits for
# the answers, so that an agent never gives up on a batch the launcher still expects)
GATE_TIMEOUT = 90.0


def prepare() -> list[str]:
    """Import what every agent imports except Zenoh, compile or load the SOMA kernel (by planning), and freeze the
    garbage collector's view of it all (a child's collections then do not write to, and so copy, those pages).
    The modules loaded, for the log."""
    loaded = [
        "numpy",
        "msgspec",
        "swarm.protocol",
        "swarm.protocol.convert",
        "swarm.planning.planners",
        "swarm.session.agent",
        "swarm.agents.robot",
        "swarm.process.endpoints",
        "swarm.session.transport",
        "swarm.process.credentials",
        "swarm.process.signals",
    ]
    for module in loaded:
        importlib.import_module(module)
    _warm_up()
    loaded.append("swarm.planning.soma_kernel")
    if "zenoh" in sys.modules:  # fork after Zenoh is loaded is unsafe: refuse rather than hand out broken agents
        raise RuntimeError("zenoh was imported before the agent template forks: it must not be")
    gc.collect()
    gc.freeze()
    return loaded


def _warm_up() -> None:
    """Do once here what every agent would do first: build the protocol's decoders of what an agent receives and
    plan a few times (numpy's and the planner's first-call work; the SOMA kernel's compilation, or its load from
    the on-disk cache)."""
    import numpy as np

    from swarm.config import build
    from swarm.contracts import Observation, RobotBody, Sensed
    from swarm.core.seeding import robot_rng
    from swarm.planning.planners import make_planner, planner_class, planner_names
    from swarm.protocol import Error, JoinOk, ProtocolError, Sense, Status, decode

    for kind in (JoinOk, Error, Sense, Status):
        try:
            decode(b"{}", kind)
        except ProtocolError:
            pass
    # an agent builds its planner's parameters from the join reply: each planner's field types resolved once here
    params = {name: build(planner_class(name).params_type, {}, "planner") for name in planner_names(installed=False)}
    body = RobotBody("warm-up", radius=0.5, moving_step=0.3, dt=1.0, bounds=(-50.0, -50.0, 50.0, 50.0))
    planner = make_planner(body, "soma", params["soma"], robot_rng(0, "warm-up"))
    sensed = Sensed(("o0", "o1"), np.array([[1.5, 0.0], [0.0, 2.0]]), np.array([0.5, 0.4]))
    for tick in range(3):
        planner.plan(Observation(tick, float(tick), "warm-up", np.zeros(2), np.array([10.0, 10.0]), sensed))


def _read_lines(sock: socket.socket, buffer: bytearray, timeout: float) -> list[bytes] | None:
    """Every complete line the launcher has sent by now (waiting up to ``timeout`` s for the first), or None at end
    of file (or a reset: the launcher closed with answers unread), or when nothing came in time."""
    while b"\n" not in buffer:
        ready, _, _ = select.select([sock], [], [], timeout)
        if not ready:
            return None
        try:
            chunk = sock.recv(1 << 20)
        except ConnectionResetError:
            return None
        if not chunk:
            return None
        buffer += chunk
    *lines, rest = bytes(buffer).split(b"\n")
    buffer[:] = rest
    return lines


def serve(control_fd: int, run: Callable[[list[str]], int]) -> int:
    """Answer fork requests until the launcher closes the socket (or goes away); ``run(argv)`` is what each agent
    runs (the command line's ``main``). The requests that arrived together are forked together, then answered in
    their order."""
    launcher = os.getppid()
    sock = socket.socket(fileno=control_fd)
    buffer = bytearray()
    try:
        while True:
            lines = _read_lines(sock, buffer, IDLE_TIMEOUT)
            if lines is None or os.getppid() != launcher:
                return 0
            try:
                gate = os.pipe()  # (read, write): the batch's agents start with a byte each from it (module doc)
            except OSError as exc:  # out of file descriptors: each request refused, as a failed fork is
                sock.sendall(b"".join(_answer({"error": f"{type(exc).__name__}: {exc}"}) for _ in lines))
                continue
            try:
                forks, pending = [], []
                for line in lines:
                    try:
                        request = json.loads(line)
                        argv = [str(a) for a in request["argv"]]
                        log = str(request["log"]) if request.get("log") else None
                        forks.append(_fork_agent(argv, run, launcher, sock, pending, gate, log))
                        pending.append(forks[-1][1])
                    except Exception as exc:  # answered, not raised: the launcher decides what to do
                        forks.append(exc)
                answers = []
                for fork in forks:
                    try:
                        if isinstance(fork, Exception):
                            raise fork
                        answers.append({"pid": _agent_pid(*fork)})
                    except Exception as exc:
                        answers.append({"error": f"{type(exc).__name__}: {exc}"})
                sock.sendall(b"".join(_answer(answer) for answer in answers))
                _release(gate[1], sum(1 for answer in answers if "pid" in answer))
            finally:
                for fd in gate:
                    os.close(fd)
    finally:
        sock.close()


def _answer(answer: dict) -> bytes:
    return json.dumps(answer).encode() + b"\n"


def _release(gate: int, agents: int) -> None:
    """Let ``agents`` agents of the batch start: a byte each. The batch's agents take them in no set order: were a
    fork's agent alive although its pid never came (a fork refused after the fact), it could take the byte of an
    answered one, which would exit, and the launcher would see that agent fail."""
    left = b"\0" * agents
    while left:
        left = left[os.write(gate, left) :]


def _fork_agent(
    argv: list[str],
    run: Callable[[list[str]], int],
    launcher: int,
    sock: socket.socket,
    pending: list[int],
    gate: tuple[int, int],
    log: str | None = None,
):
    """Fork the intermediate that forks the agent; (its pid, the pipe on which it says the agent's pid). ``pending``:
    the pipes of the forks not answered yet (not the business of this one: closed in it); ``gate``: the batch's
    (read, write) pipe, on which the template releases each agent with a byte; ``log``: a file for the agent's
    output (appended to), instead of the template's."""
    read_end, write_end = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        middle = os.fork()
    except OSError:
        os.close(read_end)
        os.close(write_end)
        raise
    if middle == 0:  # the intermediate: fork the agent, say its pid, leave (so the launcher adopts it)
        code = 0
        try:
            for fd in (read_end, gate[1], *pending):
                os.close(fd)
            me = os.getpid()  # read here: in the agent, getppid() may already be the launcher's
            agent = os.fork()
            if agent == 0:
                os.close(write_end)
                _become_agent(argv, run, launcher, me, sock, gate[0], log)  # never returns
            os.write(write_end, str(agent).encode())
        except BaseException:
            code = 1
        finally:
            os._exit(code)
    os.close(write_end)
    return middle, read_end


def _agent_pid(middle: int, read_end: int) -> int:
    try:
        ready, _, _ = select.select([read_end], [], [], 10.0)
        data = os.read(read_end, 32) if ready else b""
    finally:
        os.close(read_end)
        _reap(middle)
    if not data:
        raise RuntimeError("the fork of an agent did not report its pid within 10 s")
    return int(data)


def _reap(pid: int) -> None:
    import time

    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        done, _ = os.waitpid(pid, os.WNOHANG)
        if done:
            return
        time.sleep(0.001)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


def _robot_of(argv: list[str]) -> str:
    return argv[argv.index("--robot") + 1] if "--robot" in argv[:-1] else "?"


def _name_process(argv: list[str]) -> None:
    """``ps -o comm`` and ``top`` show ``agent <robot>`` (the command line stays the template's: only its own
    process may set that, at exec)."""
    robot = _robot_of(argv)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").prctl(15, f"agent {robot}".encode()[:15], 0, 0, 0)  # PR_SET_NAME
    except (OSError, AttributeError):
        pass


def _write_output_to(path: str) -> None:
    """This process's stdout and stderr go to ``path`` (appended), line by line."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    for target in (1, 2):
        os.dup2(fd, target)
    os.close(fd)


def _become_agent(
    argv: list[str], run: Callable[[list[str]], int], launcher: int, middle: int, sock, gate: int, log: str | None
) -> None:
    """In the forked agent: wait for the template to release it (its batch forked and answered), and to be adopted
    by the launcher, die with the launcher, run ``swarm agent``; never returns."""
    import time

    code = 1
    try:
        sock.close()
        if log is not None:
            _write_output_to(log)
        os.setsid()  # its own session, as the launcher's subprocesses: a Ctrl-C reaches the launcher, which decides
        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, signal.SIG_DFL)
        ready, _, _ = select.select([gate], [], [], GATE_TIMEOUT)
        released = bool(ready) and os.read(gate, 1) == b"\0"
        os.close(gate)
        if not released:  # the template went away before answering for us: the launcher starts our robot's agent
            sys.stderr.write(f"[template] an agent forked for {_robot_of(argv)} was not released: it exits\n")
            return
        deadline = time.monotonic() + ADOPTION_TIMEOUT
        while os.getppid() == middle and time.monotonic() < deadline:
            time.sleep(0.0005)
        die_with_parent()
        _name_process(argv)
        if os.getppid() != launcher:  # the launcher died already (or did not adopt us): nobody would reap us
            os._exit(1)
        sys.argv = ["swarm", *argv]
        try:
            code = run(argv)
        except SystemExit as exc:  # as the interpreter treats it at exit
            if exc.code is None or isinstance(exc.code, int):
                code = exc.code or 0
            else:
                print(exc.code, file=sys.stderr)
                code = 1
        except KeyboardInterrupt:
            code = 130
        except BaseException:
            traceback.print_exc()
            code = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(int(code) & 0xFF if isinstance(code, int) else 1)
