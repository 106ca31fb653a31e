"""The router process (``swarm router``): a Zenoh router opened from Python (eclipse-zenoh's ``router`` mode), so a
run can span machines without installing ``zenohd``. It carries no rules of a run: it forwards. Given a run's
credentials it admits only that run's users and applies the run's access rules to each (swarm.protocol.access), as
the world does to sessions connected to it; the world then sits behind it (``swarm world --router``).
"""

from __future__ import annotations

import tempfile
import threading

from swarm.log import say
from swarm.process.credentials import Credentials, dictionary_file
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import ZenohTransport, router_config

__all__ = ["serve_router"]


def _log(text: str) -> None:
    say(f"[router] {text}")


def serve_router(
    listen: list[str],
    zenoh_config: str | None = None,
    credentials: Credentials | None = None,
    *,
    until: threading.Event | None = None,
) -> int:
    """Route until SIGINT/SIGTERM (or until ``until`` is set); 0. ConnectionError if it cannot listen."""
    users = (credentials.users or {}) if credentials else {}
    robots = tuple(sorted(u.removeprefix("robot-") for u in users if u.startswith("robot-")))
    with tempfile.TemporaryDirectory(prefix="swarm-router-") as private:
        # Zenoh reads the users' passwords once, when the session opens: the file lives no longer than that
        dictionary = dictionary_file(credentials, private) if credentials else None
        transport = ZenohTransport.open(
            lambda: router_config(listen, zenoh_config, credentials=credentials, dictionary=dictionary, robots=robots)
        )
    stop = until or threading.Event()
    with stop_signals(lambda signum: stop.set()):
        try:
            who = f"run {credentials.run_id}'s users only" if credentials else "anyone (insecure)"
            _log(f"routing on {', '.join(listen)} for {who}")
            while not stop.wait(0.5):
                pass
        finally:
            transport.close()
    _log("stopped")
    return 0
