"""A load generator for ``swarm perf flood``: one process that puts bad commands on a robot's key as fast as it
can until the world goes (or a time limit), then prints how many it sent. Run as
``python -m swarm.process.flood CONNECT RUN_ID ROBOT CREDENTIALS SECONDS [RATE]``."""

from __future__ import annotations

import json
import sys
import time

from swarm.process.credentials import load_credentials
from swarm.process.zenoh_transport import ZenohTransport, agent_config
from swarm.protocol import Keys, encode
from swarm.protocol.access import robot_user
from swarm.protocol.convert import command

__all__ = ["flood"]


def flood(
    connect: str, run_id: str, robot: str, credentials: str, seconds: float, rate: float = 0.0
) -> dict[str, float]:
    """Put bad commands on ``robot``'s key for ``seconds`` (or until the world goes), ``rate`` a second (0: as fast
    as this process can)."""
    login = load_credentials(credentials, run_id=run_id, user=robot_user(robot))
    transport = ZenohTransport.open(lambda: agent_config(connect, None, login), retry_for=30)
    keys = Keys(run_id)
    world = {"seen": False, "alive": True}

    def on_world(key: str, present: bool) -> None:
        world["seen"] |= present
        world["alive"] = present

    try:
        transport.watch_tokens(keys.world_alive, on_world)
        put = transport.publisher(keys.cmd(robot))
        bad = encode(command(0, (0.0, 0.0), "not-the-token"))
        sent, started = 0, time.monotonic()
        while time.monotonic() - started < seconds and (world["alive"] or not world["seen"]):
            for _ in range(100):
                put(bad, None)
            sent += 100
            if rate > 0:
                ahead = sent / rate - (time.monotonic() - started)
                if ahead > 0:
                    time.sleep(ahead)
        elapsed = time.monotonic() - started
    finally:
        transport.close()
    return {"sent": sent, "seconds": elapsed, "rate": sent / elapsed if elapsed > 0 else 0.0}


if __name__ == "__main__":
    connect, run_id, robot, credentials, seconds = sys.argv[1:6]
    rate = float(sys.argv[6]) if len(sys.argv) > 6 else 0.0
    print(json.dumps(flood(connect, run_id, robot, credentials, float(seconds), rate)), flush=True)
