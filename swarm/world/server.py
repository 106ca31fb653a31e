"""The world process (``swarm world``): the rules of a run (:class:`swarm.session.world_host.WorldHost`) served
over Zenoh until the run ends, then its report. Everything that decides anything lives in the session package."""

from __future__ import annotations

import json
import tempfile
import threading
import time
import traceback
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from swarm.core.kinds import Outcome
from swarm.core.scenario import Scenario
from swarm.defaults import Exit, exit_code_of
from swarm.log import say
from swarm.process.credentials import Credentials, dictionary_file
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import ZenohTransport, agent_config, world_config
from swarm.protocol import Keys
from swarm.session.events import StopAsked
from swarm.session.transport import ThreadInbox
from swarm.session.world_host import WorldHost, WorldSettings
from swarm.session.world_loop import WorldConflict, run_world

__all__ = ["WorldOptions", "serve_world"]


@dataclass(frozen=True)
class WorldOptions:
    listen: str | None  # None: behind a router (the one endpoint in connect), listening nowhere
    settings: WorldSettings
    report: str | None = None
    zenoh_config: str | None = None
    connect: tuple[str, ...] = ()  # other Zenoh nodes (a router, another world) to connect to
    credentials: Credentials | None = None  # the world's (every user of the run); None: an insecure run


SUMMARY_ROBOTS = 12  # the end-of-run line names each robot up to this many, and counts them beyond


def _log(text: str) -> None:
    say(f"[world] {text}")


def serve_world(scenario: Scenario, seed: int, options: WorldOptions) -> int:
    """Run to the end; the exit code for the outcome (swarm.defaults). ConnectionError if it cannot listen."""
    inbox = ThreadInbox()
    try:
        _refuse_a_second_world(options)
    except WorldConflict as exc:
        _log(str(exc))
        return Exit.REFUSED
    with tempfile.TemporaryDirectory(prefix="swarm-world-") as private:
        # Zenoh reads the users' passwords once, when the session opens: the file lives no longer than that
        dictionary = dictionary_file(options.credentials, private) if options.credentials else None
        robots = tuple(r.id for r in scenario.robots)
        transport = ZenohTransport.open(
            lambda: world_config(
                options.listen,
                options.zenoh_config,
                options.connect,
                credentials=options.credentials,
                dictionary=dictionary,
                robots=robots,
                run_id=options.settings.run_id,
            )
        )
    if options.listen is None:
        _watch_the_router(transport, options.connect[0], options.credentials is not None)
    host = WorldHost(scenario, seed, options.settings, transport.send, clock=inbox.clock, log=_log)
    failure = None
    if options.credentials is None:
        _log("insecure run: anyone who can reach this endpoint may join, drive or forge (--insecure)")
    with stop_signals(lambda signum: inbox.put(StopAsked(Outcome.INTERRUPTED))):
        try:
            s = options.settings
            where = f"listening on {options.listen}" if options.listen else f"behind the router {options.connect[0]}"
            _log(f"{where}, run id {s.run_id}, {len(host.drivers)} robot(s), {s.mode}")
            outcome = run_world(host, transport, inbox, _log)
        except WorldConflict as exc:  # nothing was declared: no status, no report
            _log(str(exc))
            return Exit.REFUSED
        except Exception as exc:  # a fault of ours: said in one line, the run reported as an error
            failure = traceback.format_exc()
            _log(f"internal error: {type(exc).__name__}: {exc}")
            outcome = host.fail()
        finally:
            transport.close()
    report = host.report()
    if failure is not None:
        report["internal_error"] = failure
    _write_report(report, options.report)
    return exit_code_of(outcome)


ROUTER_SILENCE = 2.0  # seconds behind a router without a link to it before the world says so (then every 10 s)


def _watch_the_router(transport: ZenohTransport, endpoint: str, logs_in: bool) -> None:
    """Behind a router the world's session opens whether the router is up or not (Zenoh keeps trying), and agents
    can reach the world only through it: say so while there is no link to it, and once there is (a daemon thread
    that ends then, or with the process)."""
    why = "is it up, and does it accept this run's world credentials?" if logs_in else "is it up?"

    def watch() -> None:
        started, next_say, said = time.monotonic(), ROUTER_SILENCE, False
        try:
            while transport.routers() == 0 and not transport.closed:
                waited = time.monotonic() - started
                if waited >= next_say:
                    _log(f"not connected to the router {endpoint} yet ({waited:.0f} s): {why}")
                    said, next_say = True, waited + 10.0
                time.sleep(0.25)
        except Exception:  # the session closed under us: the run is over
            return
        if said and not transport.closed:
            _log(f"connected to the router {endpoint}")

    threading.Thread(target=watch, name="router watch", daemon=True).start()


def _refuse_a_second_world(options: WorldOptions) -> None:
    """Joined to other nodes, look for a world of this run there first, logged in as the run's world (a world's own
    access rules would hide the other from it)."""
    keys = Keys(options.settings.run_id)
    for endpoint in options.connect if options.credentials is not None else ():
        try:
            probe = ZenohTransport.open(lambda endpoint=endpoint: agent_config(endpoint, None, options.credentials))
        except ConnectionError:
            continue  # nothing there (yet) that would accept the run's world
        try:
            if probe.tokens(keys.world_alive, timeout=1.0):
                raise WorldConflict(f"a world for run {keys.run_id!r} is already alive on this network; not starting")
        finally:
            probe.close()


def _write_report(report: dict, path_text: str | None) -> None:
    robots = report["robots"]
    if len(robots) <= SUMMARY_ROBOTS:
        summary = ", ".join(
            f"{r['id']}: {r['status']}" + (f" at tick {r['catch_tick']}" if r["caught"] else "") for r in robots
        )
    else:  # one line a reader can take in: how many ended how (each robot is in the report)
        statuses = Counter(str(r["status"]) for r in robots)
        summary = f"{len(robots)} robots: " + ", ".join(f"{count} {status}" for status, count in statuses.most_common())
    _log(f"run ended: {report['outcome']} after {report['ticks']} ticks ({summary}); collisions {report['collisions']}")
    if not path_text:
        return
    path = Path(path_text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        _log(f"cannot write report {path}: {exc.strerror or exc}")
