"""TLS across hosts (issue 30, item 4): with ``--tls`` a capture on the bridge between the world's host and the
agents' finds no command, no token and no sense in clear (without it, the same capture finds them all); an agent
with another run's CA, or none, is refused in one line; whole runs over TLS, through ``swarm run`` and through a
router, end caught; bad TLS flags are one line, exit 2."""

from __future__ import annotations

import json
import re
import shutil
import socket
import struct
import subprocess
import threading
import time

import pytest

from swarm.process.credentials import Credentials
from swarm.process.tls import client_files, ensure_server_certificate
from swarm.protocol.access import WORLD
from tests.support.netns import hosts, why_no_namespaces
from tests.support.procs import ROOT, SWARM, credentials_of, endpoint, spawn, stop, wait_for_text

pytest.importorskip("cryptography")

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
PORT = 7447  # every host has its own ports
SOL_PACKET, PACKET_ADD_MEMBERSHIP, PACKET_MR_PROMISC, ETH_P_ALL = 263, 1, 1, 3


class Capture:
    """Every frame crossing a bridge, read by a raw AF_PACKET socket on a thread of the test (no tcpdump needed)."""

    def __init__(self, interface: str):
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
        self.sock.bind((interface, 0))
        # promiscuous: frames the bridge forwards between its ports reach the bridge's own socket as well
        membership = struct.pack("iHH8s", socket.if_nametoindex(interface), PACKET_MR_PROMISC, 0, b"")
        self.sock.setsockopt(SOL_PACKET, PACKET_ADD_MEMBERSHIP, membership)
        self.sock.settimeout(0.2)
        self.frames: list[bytes] = []
        self._stopping = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)

    def _read(self) -> None:
        while not self._stopping.is_set():
            try:
                self.frames.append(self.sock.recv(262144))
            except TimeoutError:
                continue
            except OSError:
                return

    def __enter__(self) -> Capture:
        self._reader.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stopping.set()
        self._reader.join(timeout=5)
        self.sock.close()

    def seen(self) -> bytes:
        return b"\n".join(self.frames)


def in_clear(captured: bytes, run_id: str) -> dict[str, bool]:
    """What of a run's traffic a capture shows in clear: its messages' JSON and its key expressions."""
    return {
        "sense": re.search(rb'"type": ?"sense"', captured) is not None,
        "cmd": re.search(rb'"type": ?"cmd"', captured) is not None,
        "token": re.search(rb'"token": ?"[^"]+"', captured) is not None,
        "keys": f"swarm/{run_id}/".encode() in captured,
    }


@pytest.mark.skipif(why_no_namespaces() is not None, reason=str(why_no_namespaces()))
@pytest.mark.parametrize("tls", [True, False], ids=["tls", "plain-control"])
def test_a_capture_on_the_bridge_finds_no_command_token_or_sense_in_clear_over_tls(tmp_path, tls):
    """The world on host W, the three agents on host B; every frame on the bridge between them captured. Over TLS no
    sense, no cmd, no token (of any command: the ``"token":`` field itself), no key expression of the run and no
    password appear; the plain run (the control: the capture does see the traffic) shows all of them."""
    run_id = f"tls-capture-{'on' if tls else 'off'}"
    keys = credentials_of(run_id, WORLD, ["a", "b", "c"]).parent
    report, world_log = tmp_path / "report.json", tmp_path / "world.log"
    with hosts("W", "B") as net, Capture(net.bridge) as capture:
        secure = ["--tls", "--tls-names", net.address("W")] if tls else []
        world = net.spawn(
            "W",
            ["world", THREE, "--listen", f"tcp/0.0.0.0:{PORT}", "--run-id", run_id, "--report", str(report)]
            + ["--credentials", str(keys), *secure],
            world_log,
        )
        agents = None
        try:
            if tls:  # the world makes the run's CA and its certificate before it listens
                assert wait_for_text(world_log, "TLS:", timeout=60), world_log.read_text()[-2000:]
            agents = net.spawn(
                "B",
                ["agents", "--connect", f"tcp/{net.address('W')}:{PORT}", "--run-id", run_id, "--robots", "a,b,c"]
                + ["--credentials", str(keys), "--logs", str(tmp_path / "B"), *secure[:1]],
                tmp_path / "agents.log",
            )
            assert world.wait(timeout=120) == 0, world_log.read_text()[-3000:]
            assert agents.wait(timeout=30) == 0, (tmp_path / "agents.log").read_text()[-2000:]
        finally:
            stop(world, *([agents] if agents else []))
        time.sleep(0.3)  # the last frames of the sessions' close
    captured = capture.seen()
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and all(r["joins"] == 1 for r in data["robots"]), data["robots"]
    found = in_clear(captured, run_id)
    print(f"tls={tls}: {len(capture.frames)} frames, {len(captured)} bytes captured; in clear: {found}")
    assert len(captured) > 20_000, "the capture saw (almost) nothing of the run"
    if tls:
        assert not any(found.values()), found
        password = json.loads((keys / "robot-a.json").read_text())["password"].encode()
        assert password not in captured
    else:
        assert all(found.values()), found


def other_run_ca(tmp_path, run_id: str, robot: str) -> str:
    """``robot``'s true credentials file, copied beside a CA of another run (made as the world makes one)."""
    folder = tmp_path / "other"
    folder.mkdir()
    login = folder / f"robot-{robot}.json"
    shutil.copy(credentials_of(run_id, f"robot-{robot}"), login)
    ensure_server_certificate(folder, run_id, WORLD, ["127.0.0.1"])
    return str(login)


def test_an_agent_with_another_runs_ca_or_none_or_no_tls_is_refused_in_one_line(tmp_path):
    run_id, where = "tls-refused", endpoint()
    keys = credentials_of(run_id, WORLD, ["a", "b", "c"]).parent
    world_log = tmp_path / "world.log"
    world = spawn(
        ["world", THREE, "--listen", where, "--run-id", run_id, "--credentials", str(keys), "--tls"]
        + ["--join-timeout", "60"],
        log=world_log,
    )
    tls_where = where.replace("tcp/", "tls/")
    try:
        assert wait_for_text(world_log, "TLS:", timeout=60), world_log.read_text()
        time.sleep(1.0)  # the world listens
        cases = {  # login flags -> (exit code, the line)
            "another CA": (
                ["--credentials", other_run_ca(tmp_path, run_id, "a"), "--tls"],
                4,
                f"{tls_where} refused robot-a's TLS session: its certificate is not one the run's CA",
            ),
            "no CA": (
                ["--credentials", str(tmp_path / "bare" / "robot-a.json"), "--tls"],
                2,
                "bare/tls/ca.pem: no CA certificate (copy tls/ca.pem of the run's credentials directory there)",
            ),
            "no TLS": (
                ["--credentials", str(keys / "robot-a.json")],
                4,
                f"{where} refused robot-a's credentials: it answers, but not to them",
            ),
        }
        (tmp_path / "bare").mkdir()
        shutil.copy(keys / "robot-a.json", tmp_path / "bare" / "robot-a.json")
        for case, (login, code, line) in cases.items():
            started = time.monotonic()
            result = subprocess.run(
                [*SWARM, "agent", "--connect", where, "--run-id", run_id, "--robot", "a", "--join-timeout", "1"]
                + login,
                capture_output=True,
                text=True,
                timeout=60,
            )
            took = time.monotonic() - started
            print(f"{case}: exit {result.returncode} after {took:.1f} s: {result.stderr.strip()}")
            assert result.returncode == code, (case, result.stderr)
            assert line in result.stderr and "Traceback" not in result.stderr, (case, result.stderr)
            assert took < 20, (case, took)
    finally:
        stop(world)


def test_a_run_over_tls_with_a_recorder_ends_caught(tmp_path):
    """swarm run --tls: the world listens on tls/127.0.0.1, its agents and its recorder connect over TLS."""
    report, rrd = tmp_path / "report.json", tmp_path / "run.rrd"
    result = subprocess.run(
        [*SWARM, "run", THREE, "--tls", "--credentials", str(tmp_path / "keys"), "--report", str(report)]
        + ["--record", str(rrd)],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        env={**__import__("os").environ, "HOME": str(tmp_path)},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert json.loads(report.read_text())["outcome"] == "caught"
    assert "[world] TLS:" in result.stderr and rrd.stat().st_size > 0
    assert (tmp_path / "keys" / "tls" / "ca.pem").is_file() and (tmp_path / "keys" / "ca" / "ca-key.pem").is_file()


def test_a_run_through_a_router_over_tls_ends_caught(tmp_path):
    """The router listens over TLS with its own certificate (of the run's CA, made by the world), the world connects
    to it over TLS, the agents reach the world through it over TLS."""
    run_id, router_at = "tls-routed", endpoint()
    keys = credentials_of(run_id, WORLD, ["a", "b", "c"]).parent
    report = tmp_path / "report.json"
    world = spawn(
        ["world", THREE, "--router", router_at, "--run-id", run_id, "--credentials", str(keys), "--tls"]
        + ["--report", str(report)],
        log=tmp_path / "world.log",
    )
    router = agents = None
    try:
        assert wait_for_text(tmp_path / "world.log", "TLS:", timeout=60)  # the run's CA is made
        router = spawn(
            ["router", "--listen", router_at, "--run-id", run_id, "--credentials", str(keys), "--tls"],
            log=tmp_path / "router.log",
        )
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30), (tmp_path / "router.log").read_text()
        agents = spawn(
            ["agents", "--connect", router_at, "--run-id", run_id, "--robots", "a,b,c", "--credentials", str(keys)]
            + ["--tls"],
            log=tmp_path / "agents.log",
        )
        assert world.wait(timeout=120) == 0, (tmp_path / "world.log").read_text()[-3000:]
        assert agents.wait(timeout=30) == 0, (tmp_path / "agents.log").read_text()[-2000:]
        assert json.loads(report.read_text())["outcome"] == "caught"
        assert "tls/" in (tmp_path / "router.log").read_text()
    finally:
        stop(world, *(p for p in (router, agents) if p is not None))


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["world", THREE, "--insecure", "--tls"], "TLS (--tls or a tls/ endpoint) needs the run's credentials"),
        (["world", THREE, "--insecure", "--listen", "tls/127.0.0.1:7447"], "needs the run's credentials"),
        (["world", THREE, "--tls-names", "10.0.0.5"], "--tls-names names the hosts of a TLS certificate: add --tls"),
        (["world", THREE, "--tls", "--tls-names", "world lab"], "--tls: 'world lab' is neither an IP address nor"),
        (["world", THREE, "--tls", "--listen", "udp/127.0.0.1:7447"], "TLS runs over TCP"),
        (["router", "--insecure", "--tls"], "needs the run's credentials"),
        (["agents", "--robots", "a", "--credentials", "{empty}", "--tls"], "no robot-a.json there"),
        (["run", THREE, "--tls", "--insecure"], "--tls needs the run's credentials, not --insecure"),
    ],
)
def test_bad_tls_flags_are_one_line(args, line, tmp_path):
    (tmp_path / "empty").mkdir()
    args = [a.replace("{empty}", str(tmp_path / "empty")) for a in args]
    if args[0] == "world" and "--insecure" not in args:
        args += ["--credentials", str(tmp_path / "keys")]
    result = subprocess.run([*SWARM, *args], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert line in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_swarm_agents_checks_the_ca_once_before_it_starts_any_agent(tmp_path):
    shutil.copy(credentials_of("tls-no-ca", "robot-a"), tmp_path / "robot-a.json")
    result = subprocess.run(
        [*SWARM, "agents", "--run-id", "tls-no-ca", "--robots", "a", "--credentials", str(tmp_path), "--tls"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip() == (
        f"swarm agents: error: --tls: {tmp_path}/tls/ca.pem: no CA certificate (copy tls/ca.pem of the run's "
        "credentials directory there)"
    )


def test_every_config_builder_adds_the_same_tls_block(tmp_path):
    from swarm.process.zenoh_transport import agent_config, router_config, world_config

    files = ensure_server_certificate(tmp_path, "lab", "world", ["127.0.0.1"])
    world = Credentials("lab", "world", "pw", {"world": "pw"}, tls=files)
    client = Credentials("lab", "robot-a", "pw", tls=client_files(tmp_path))

    def tls_of(config) -> dict:
        return json.loads(config.get_json("transport/link/tls"))

    dictionary = tmp_path / "users.txt"
    served = tls_of(world_config("tls/127.0.0.1:7447", credentials=world, dictionary=dictionary, run_id="lab"))
    assert served["root_ca_certificate"] == str(files.ca)
    assert served["listen_certificate"] == str(files.certificate)
    assert served["listen_private_key"] == str(files.key)
    assert tls_of(router_config(["tls/127.0.0.1:7447"], credentials=world, dictionary=dictionary)) == served
    connecting = tls_of(agent_config("tls/127.0.0.1:7447", credentials=client))
    assert connecting["root_ca_certificate"] == str(files.ca) and connecting["listen_certificate"] is None
