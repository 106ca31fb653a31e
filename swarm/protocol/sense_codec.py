"""Every robot's ``sense`` message of a tick, straight from the world's :class:`swarm.core.views.Views` to bytes.

The bytes are exactly those of ``encode(sense_from_observation(observation, ...))`` (the tests check it on random
worlds), but built without a message object per robot and per sensed body: a tick's numbers are written by
msgspec's own float writer in one call and split, each body (a robot, a disc, a shape) is written once per tick and
shared by every robot that senses it, and each robot's message is one join of those pieces. Shapes and scans are
rare and large: they go through the message types as before (:func:`shape_message`, :func:`laser_scan`).
"""

from __future__ import annotations

from collections.abc import Sequence

import msgspec
import numpy as np

from swarm.core.views import Views
from swarm.ids import map_segment_id
from swarm.protocol.codec import encode
from swarm.protocol.convert import laser_scan, shape_message
from swarm.protocol.messages import PROTOCOL_VERSION

__all__ = ["SenseEncoder"]

_json = msgspec.json.encode


def _numbers(values: np.ndarray) -> list[bytes]:
    """Each float as msgspec writes it in a message (the shortest form that reads back to the same bits)."""
    if not len(values):
        return []
    return _json(values.tolist())[1:-1].split(b",")


class SenseEncoder:
    """Built once for a world's robots and bodies; :meth:`encode` then writes a tick's messages."""

    def __init__(self, robot_ids: Sequence[str], target_ids: Sequence[str | None], obstacle_ids: Sequence[str]):
        self._robot = [b',"robot":' + _json(r) + b',"position":[' for r in robot_ids]
        self._target_id = [b',"target_id":' + _json(t) + b',"obstacles":[' for t in target_ids]
        self._peer = [b'{"id":' + _json(r) + b',"position":[' for r in robot_ids]
        self._obstacle = [b'{"id":' + _json(o) + b',"position":[' for o in obstacle_ids]
        self._map: dict[int, bytes] = {}  # a map segment's shape, written once: the map does not move
        self._end = b',"v":' + _json(PROTOCOL_VERSION) + b"}"

    def encode(self, views: Views, robots: Sequence[int], deadline: float | None) -> list[bytes]:
        """The ``sense`` payload of each robot (by index) in ``robots``, in that order."""
        n, m = len(views.robot_ids), len(views.obstacle_ids)
        numbers = _numbers(
            np.concatenate(
                [
                    views.positions.ravel(),
                    views.radii,
                    views.headings,
                    np.where(views.has_target[:, None], views.targets, 0.0).ravel(),
                    views.obstacle_positions.ravel(),
                    views.obstacle_radii,
                    views.velocities.ravel(),
                    views.obstacle_velocities.ravel(),
                ]
            ).astype(float, copy=False)
        )
        xy = [x + b"," + y for x, y in zip(numbers[0 : 2 * n : 2], numbers[1 : 2 * n : 2])]
        radii, headings = numbers[2 * n : 3 * n], numbers[3 * n : 4 * n]
        targets = [
            b"[" + x + b"," + y + b"]" for x, y in zip(numbers[4 * n : 6 * n : 2], numbers[4 * n + 1 : 6 * n : 2])
        ]
        o = numbers[6 * n : 6 * n + 3 * m]
        u = numbers[6 * n + 3 * m :]  # the robots' velocities, then the obstacles'
        moving = [b',"velocity":[' + x + b"," + y + b"]}" for x, y in zip(u[0::2], u[1::2])]
        obstacles = [
            head + x + b"," + y + b'],"radius":' + r + tail
            for head, x, y, r, tail in zip(self._obstacle, o[0 : 2 * m : 2], o[1 : 2 * m : 2], o[2 * m :], moving[n:])
        ]
        peers = [head + p + b'],"radius":' + r + tail for head, p, r, tail in zip(self._peer, xy, radii, moving)]
        head = b'{"type":"sense","tick":' + _json(int(views.tick)) + b',"time":' + _json(views.time)
        middle = b'],"deadline":' + _json(deadline)
        shapes = self._shapes(views)
        has_target, lidar = views.has_target.tolist(), views.lidar.tolist()
        seen, seen_start = views.obstacles.index.tolist(), views.obstacles.start.tolist()
        near, near_start = views.peers.index.tolist(), views.peers.start.tolist()
        out = []
        for i in robots:
            parts = [head, self._robot[i], xy[i], b'],"target":', targets[i] if has_target[i] else b"null"]
            parts.append(self._target_id[i])
            parts.append(b",".join([obstacles[k] for k in seen[seen_start[i] : seen_start[i + 1]]]))
            parts.append(b'],"peers":[')
            parts.append(b",".join([peers[k] for k in near[near_start[i] : near_start[i + 1]]]))
            parts.append(middle)
            if shapes is not None:
                parts.append(shapes(i))
            parts.append(b',"heading":')
            parts.append(headings[i])
            if lidar[i]:
                scan = views.scans.get(i)
                if scan is not None:
                    parts.append(b',"scan":' + encode(laser_scan(scan)))
            parts.append(self._end)
            out.append(b"".join(parts))
        return out

    def _shapes(self, views: Views):
        """A function giving robot i's ``,"shapes":[...]`` (or nothing when it senses none); None in a world where
        nobody senses a shape this tick."""
        rows, pieces = views.shapes, views.map_pieces
        if not len(rows.index) and not len(pieces.index):
            return None
        written = {}  # the shapes' own: they may move, so written anew each tick
        for k in set(rows.index.tolist()):
            shape = shape_message(views.shape_ids[k], views.shape_vertices[k], views.shape_closed[k],
                                  views.shape_thickness[k])  # fmt: skip
            written[k] = encode(shape)
        for k in set(pieces.index.tolist()) - self._map.keys():
            self._map[k] = encode(shape_message(map_segment_id(k), views.map_segments[k], False, 0.0))

        def of_robot(i: int) -> bytes:
            which = [written[k] for k in rows.of_robot(i).tolist()] + [
                self._map[k] for k in pieces.of_robot(i).tolist()
            ]
            return b',"shapes":[' + b",".join(which) + b"]" if which else b""

        return of_robot
