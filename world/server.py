"""The world process (``swarm world``): the rules of a run (:class:`swarm.session.world_host.WorldHost`) served
over Zenoh until the run ends, then its report. Everything that decides anything lives in the session package."""

from __future__ import annotations

import json
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from swarm.core.kinds import Outcome
from swarm.core.scenario import Scenario
from swarm.defaults import Exit, exit_code_of
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import ZenohTransport, world_config
from swarm.session.events import StopAsked
from swarm.session.transport import ThreadInbox
from swarm.session.world_host import WorldHost, WorldSettings
from swarm.session.world_loop import WorldConflict, run_world

__all__ = ["WorldOptions", "serve_world"]


@dataclass(frozen=True)
class WorldOptions:
    listen: str
    settings: WorldSettings
    report: str | None = None
    zenoh_config: str | None = None
    connect: tuple[str, ...] = ()  # other Zenoh nodes (a router, another world) to connect to


def _log(text: str) -> None:
    print(f"[world] {text}", file=sys.stderr, flush=True)


def serve_world(scenario: Scenario, seed: int, options: WorldOptions) -> int:
    """Run to the end; the exit code for the outcome (swarm.defaults). ConnectionError if it cannot listen."""
    inbox = ThreadInbox()
    transport = ZenohTransport.open(lambda: world_config(options.listen, options.zenoh_config, options.connect))
    host = WorldHost(scenario, seed, options.settings, transport.send, clock=inbox.clock, log=_log)
    failure = None
    with stop_signals(lambda signum: inbox.put(StopAsked(Outcome.INTERRUPTED))):
        try:
            s = options.settings
            _log(f"listening on {options.listen}, run id {s.run_id}, {len(host.drivers)} robot(s), {s.mode}")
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


def _write_report(report: dict, path_text: str | None) -> None:
    summary = ", ".join(
        f"{r['id']}: {r['status']}" + (f" at tick {r['catch_tick']}" if r["caught"] else "") for r in report["robots"]
    )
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
