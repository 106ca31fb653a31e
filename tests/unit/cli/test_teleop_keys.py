"""swarm teleop's core: the bytes of a key, its effect on the command, the command as a plan."""

import math

import numpy as np
import pytest

from swarm.cli.teleop_keys import STEPS, DriveCommand, Limits, after_key, describe, limits_of, plan_of, split_keys
from swarm.protocol.messages import Kinematics

HOLONOMIC = Limits(holonomic=True, max_speed=1.0, max_turn=0.0, dt=0.1)
UNICYCLE = Limits(holonomic=False, max_speed=0.5, max_turn=2.0, dt=0.1)


def pressed(keys: list[str], limits: Limits) -> DriveCommand:
    command = DriveCommand()
    for key in keys:
        command = after_key(command, key, limits)
    return command


def test_arrow_sequences_both_spellings_and_other_bytes_skipped():
    keys, rest = split_keys(b"\x1b[A\x1b[Bx\x1bOC\x1b[D q\x1b[Z")
    assert keys == ["up", "down", "right", "left", "stop", "quit"] and rest == b""


@pytest.mark.parametrize("cut", [b"\x1b", b"\x1b["])
def test_a_sequence_cut_by_a_read_is_kept_for_the_next(cut):
    keys, rest = split_keys(b"\x1b[A" + cut)
    assert keys == ["up"] and rest == cut
    assert split_keys(rest + b"\x1b[A"[len(cut) :]) == (["up"], b"")


def test_holonomic_arrows_are_world_axes_in_fifths_of_the_top_speed():
    command = pressed(["right", "right", "up"], HOLONOMIC)
    assert (command.first, command.second) == pytest.approx((2 / STEPS, 1 / STEPS))
    assert pressed(["left", "down"], HOLONOMIC) == DriveCommand(-1 / STEPS, -1 / STEPS)


def test_never_beyond_the_limits_and_back_to_exactly_zero():
    fast = pressed(["up"] * (STEPS + 3), UNICYCLE)
    assert fast.first == UNICYCLE.max_speed
    turning = pressed(["left"] * (STEPS + 3), UNICYCLE)
    assert turning.second == UNICYCLE.max_turn
    assert pressed(["up"] * 3 + ["down"] * 3, UNICYCLE).first == 0.0


def test_steering_robots_up_is_speed_left_is_counter_clockwise():
    command = pressed(["up", "left", "left"], UNICYCLE)
    assert (command.first, command.second) == pytest.approx((0.5 / STEPS, 2 * 2.0 / STEPS))
    assert pressed(["right"], UNICYCLE).second < 0


def test_space_stops_q_quits_and_other_keys_change_nothing():
    moving = pressed(["up", "right"], HOLONOMIC)
    assert after_key(moving, "stop", HOLONOMIC) == DriveCommand()
    assert after_key(moving, "quit", HOLONOMIC) == DriveCommand(moving.first, moving.second, quit=True)
    assert after_key(moving, "home", HOLONOMIC) == moving


def test_holonomic_plan_is_a_waypoint_one_tick_away_within_the_top_speed():
    here = np.array([1.0, 2.0])
    plan = plan_of(DriveCommand(0.6, 0.0), HOLONOMIC, here)
    assert plan.velocity is None and plan.waypoint == pytest.approx([1.06, 2.0])
    diagonal = plan_of(DriveCommand(1.0, 1.0), HOLONOMIC, here)  # each component at the limit: the norm is clipped
    assert np.hypot(*(diagonal.waypoint - here)) == pytest.approx(HOLONOMIC.max_speed * HOLONOMIC.dt)


def test_steering_plan_is_the_velocity_staying_put_as_its_waypoint():
    plan = plan_of(DriveCommand(0.3, -0.4), UNICYCLE, np.array([1.0, 2.0]))
    assert plan.velocity == (0.3, -0.4) and plan.waypoint == pytest.approx([1.0, 2.0])
    assert describe(DriveCommand(0.3, -0.4), UNICYCLE) == "v +0.30 m/s ω -0.40 rad/s"
    assert describe(DriveCommand(0.3, -0.4), HOLONOMIC) == "vx +0.30 vy -0.40 m/s"


def test_limits_from_the_join_reply():
    assert limits_of(None, moving_step=0.5, dt=0.25) == Limits(True, 2.0, 0.0, 0.25)
    unicycle = Kinematics(kind="unicycle", max_speed=1.0, max_angular_speed=1.5)
    assert limits_of(unicycle, 0.5, 0.1) == Limits(False, 1.0, 1.5, 0.1)
    car = Kinematics(kind="ackermann", max_speed=2.0, wheelbase=0.5, max_steering=math.radians(45))
    assert limits_of(car, 0.5, 0.1).max_turn == pytest.approx(2.0 * 1.0 / 0.5)
