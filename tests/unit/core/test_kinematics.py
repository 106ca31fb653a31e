"""Robot kinematics (swarm/core/kinematics.py): exact integration, limits, waypoint control, noise, config errors."""

import itertools
import math

import numpy as np
import pytest

from swarm.config import ConfigError
from swarm.core.kinematics import (
    DEFAULT_MAX_STEERING,
    HOLONOMIC,
    DriveState,
    KinematicsSpec,
    advance,
    holonomic_heading,
    kinematics_from_table,
    max_curvature,
    speed_limit,
    toward_waypoint,
    wrap_angle,
)

UNICYCLE = kinematics_from_table({"kind": "unicycle", "max_speed": 1.0, "max_angular_speed": 90}, "r")
CAR = kinematics_from_table({"kind": "ackermann", "max_speed": 1.0, "wheelbase": 0.5, "max_steering": 30}, "r")


def drive(spec, state, waypoint, *, dt=0.1, max_speed=1.0, ticks=1000, tolerance=1e-3):
    """Follow a fixed waypoint; the states visited (the last one within ``tolerance`` of it, if reached)."""
    states = [state]
    for _ in range(ticks):
        if math.hypot(waypoint[0] - state.x, waypoint[1] - state.y) < tolerance:
            break
        v, omega = toward_waypoint(spec, state, waypoint[0], waypoint[1], dt, max_speed)
        state = advance(spec, state, v, omega, dt, max_speed, None)
        states.append(state)
    return states


def series_sinc(u):
    """sin(u)/u by its series, accurate to a double's precision for |u| < 0.05: the reference near 0."""
    u2 = u * u
    return 1.0 - u2 / 6.0 * (1.0 - u2 / 20.0 * (1.0 - u2 / 42.0 * (1.0 - u2 / 72.0)))


# -- integration ---------------------------------------------------------------------------------------------------


def test_straight_line_is_exact():
    heading = math.radians(37.0)
    state = DriveState(1.0, -2.0, heading)
    for tick in range(1, 101):
        state = advance(UNICYCLE, state, 0.8, 0.0, 0.1, 1.0, None)
        distance = 0.08 * tick
        assert state.x == pytest.approx(1.0 + distance * math.cos(heading), abs=1e-13)
        assert state.y == pytest.approx(-2.0 + distance * math.sin(heading), abs=1e-13)
        assert state.heading == heading and state.omega == 0.0
    one = advance(UNICYCLE, DriveState(0.0, 0.0, 0.0), 0.5, 0.0, 1.0, 1.0, None)
    assert (one.x, one.y, one.heading) == (0.5, 0.0, 0.0)  # exactly: along +x nothing is rounded


def midpoint_integration(x, y, heading, v, omega, dt, steps=200_000):
    """A fine integration of ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω: Euler steps taken at each step's middle heading."""
    h = dt / steps
    headings = heading + omega * h * (np.arange(steps) + 0.5)
    return x + v * h * np.cos(headings).sum(), y + v * h * np.sin(headings).sum(), heading + omega * dt


@pytest.mark.parametrize("seed", range(8))
def test_arc_matches_a_fine_integration(seed):
    rng = np.random.default_rng(seed)
    x, y, heading = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)
    v, omega, dt = rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(0.05, 1.0)
    state = advance(HOLONOMIC, DriveState(x, y, heading), v, omega, dt, 10.0, None)
    fine_x, fine_y, fine_heading = midpoint_integration(x, y, heading, v, omega, dt)
    assert abs(state.x - fine_x) < 1e-9 and abs(state.y - fine_y) < 1e-9
    assert abs(wrap_angle(state.heading - fine_heading)) < 1e-12
    assert -math.pi < state.heading <= math.pi


def test_turn_rate_to_zero_is_continuous():
    """From ω = 1 down to ω = 1e-300 and 0 the move is sinc-exact: no loss of precision at the series switch."""
    v, dt, heading = 1.3, 0.7, 0.4
    straight = advance(HOLONOMIC, DriveState(0.0, 0.0, heading), v, 0.0, dt, 10.0, None)
    previous_gap = math.inf
    for omega in [10.0**-k for k in range(0, 301, 3)] + [5e-324, 0.0]:
        moved = advance(HOLONOMIC, DriveState(0.0, 0.0, heading), v, omega, dt, 10.0, None)
        half = omega * dt / 2
        reference = v * dt * (series_sinc(half) if half < 0.05 else math.sin(half) / half)
        assert moved.x == pytest.approx(reference * math.cos(heading + half), rel=1e-15, abs=1e-300)
        assert moved.y == pytest.approx(reference * math.sin(heading + half), rel=1e-15, abs=1e-300)
        gap = math.hypot(moved.x - straight.x, moved.y - straight.y)
        assert gap <= previous_gap and gap <= abs(v) * dt * omega * dt / 2 + 1e-16
        previous_gap = gap
    # either side of the series switch at |ω·dt/2| = 1e-4 the moves agree to a double's precision
    below = advance(HOLONOMIC, DriveState(0.0, 0.0, heading), v, 2e-4 * (1 - 1e-12) / dt, dt, 10.0, None)
    above = advance(HOLONOMIC, DriveState(0.0, 0.0, heading), v, 2e-4 * (1 + 1e-12) / dt, dt, 10.0, None)
    assert math.hypot(below.x - above.x, below.y - above.y) < 1e-15


def test_chord_deviates_from_the_arc_by_at_most_v_dt_omega_dt_over_8():
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(300):
        v, dt = rng.uniform(-3, 3), rng.uniform(0.05, 1.0)
        omega = rng.uniform(-1, 1) * rng.choice([1e-6, 0.1, 1.0, math.pi]) / dt  # one tick's turn up to a half turn
        heading = rng.uniform(-math.pi, math.pi)
        end = advance(HOLONOMIC, DriveState(0.0, 0.0, heading), v, omega, dt, 10.0, None)
        # the arc's points, in closed forms that keep their precision as ω → 0
        t = np.linspace(0.0, dt, 2001)
        half = omega * t / 2
        along = v * t * np.sinc(half / np.pi)  # np.sinc(x) = sin(πx)/(πx)
        arc = np.stack([along * np.cos(heading + half), along * np.sin(heading + half)], axis=1)
        chord = np.array([end.x, end.y])
        share = np.clip(arc @ chord / (chord @ chord), 0.0, 1.0)
        deviation = np.hypot(*(arc - share[:, None] * chord).T).max()
        bound = abs(v) * dt * abs(omega * dt) / 8
        assert deviation <= bound * (1 + 1e-9) + 1e-15
        worst = max(worst, deviation / bound)
    assert worst > 0.95  # the bound is tight: small turns come within a few per cent of it


def test_wrap_angle_is_in_minus_pi_to_pi():
    assert wrap_angle(math.pi) == math.pi and wrap_angle(-math.pi) == math.pi
    assert wrap_angle(0.25) == 0.25 and wrap_angle(-0.25) == -0.25  # inside: unchanged, bit for bit
    for angle in np.random.default_rng(3).uniform(-100, 100, 1000).tolist():
        wrapped = wrap_angle(angle)
        assert -math.pi < wrapped <= math.pi
        assert math.cos(wrapped) == pytest.approx(math.cos(angle), abs=1e-12)
        assert math.sin(wrapped) == pytest.approx(math.sin(angle), abs=1e-12)


# -- limits --------------------------------------------------------------------------------------------------------


def test_unicycle_limits_hold_over_random_commands():
    spec = kinematics_from_table(
        {
            "kind": "unicycle",
            "max_speed": 1.5,
            "max_angular_speed": 120,
            "max_acceleration": 2.0,
            "max_angular_acceleration": 400,
            "reverse": True,
        },
        "r",
    )
    rng = np.random.default_rng(11)
    dt, state = 0.1, DriveState(0.0, 0.0, 0.0)
    for v_cmd, omega_cmd in rng.uniform(-10, 10, (2000, 2)).tolist():
        moved = advance(spec, state, v_cmd, omega_cmd, dt, 1.5, None)
        assert abs(moved.v) <= 1.5 and abs(moved.omega) <= math.radians(120) + 1e-12
        assert abs(moved.v - state.v) <= 2.0 * dt + 1e-12
        assert abs(moved.omega - state.omega) <= math.radians(400) * dt + 1e-12
        assert math.hypot(moved.x - state.x, moved.y - state.y) <= 1.5 * dt + 1e-12
        state = moved


def test_unicycle_default_turn_rate_is_a_half_turn_per_tick():
    spec = kinematics_from_table({"kind": "unicycle"}, "r")
    moved = advance(spec, DriveState(0.0, 0.0, 0.0), 0.0, 100.0, 0.5, 1.0, None)
    assert moved.omega == math.pi / 0.5 and moved.heading == math.pi


def test_ackermann_limits_hold_over_random_commands():
    spec = kinematics_from_table(
        {
            "kind": "ackermann",
            "max_speed": 2.0,
            "max_acceleration": 3.0,
            "wheelbase": 0.4,
            "max_steering": 35,
            "max_steering_rate": 60,
            "reverse": True,
        },
        "r",
    )
    rng = np.random.default_rng(12)
    dt, state, lock = 0.1, DriveState(0.0, 0.0, 0.0), math.radians(35)
    for v_cmd, omega_cmd in rng.uniform(-10, 10, (2000, 2)).tolist():
        moved = advance(spec, state, v_cmd, omega_cmd, dt, 2.0, None)
        assert abs(moved.v) <= 2.0 and abs(moved.v - state.v) <= 3.0 * dt + 1e-12
        assert abs(moved.steering) <= lock and abs(moved.steering - state.steering) <= math.radians(60) * dt + 1e-12
        assert moved.omega == pytest.approx(moved.v * math.tan(moved.steering) / 0.4, abs=1e-15)
        assert abs(moved.omega) <= abs(moved.v) * max_curvature(spec) + 1e-12
        state = moved


def test_holonomic_velocity_command_turns_freely_and_is_speed_limited():
    moved = advance(HOLONOMIC, DriveState(0.0, 0.0, 0.0), 5.0, 50.0, 0.1, 2.0, None)
    assert moved.v == 2.0 and moved.omega == 50.0  # no angular limit
    assert moved.heading == pytest.approx(wrap_angle(5.0))
    assert moved.x == pytest.approx(2.0 / 50.0 * math.sin(5.0)) and moved.y == pytest.approx(0.04 * (1 - math.cos(5)))


def test_holonomic_heading_follows_the_move():
    assert holonomic_heading(0.3, 0.0, 0.0) == 0.3
    assert holonomic_heading(0.3, -1.0, 0.0) == math.pi
    assert holonomic_heading(0.3, 0.0, -2.0) == -math.pi / 2
    assert holonomic_heading(0.3, 1e-300, 1e-300) == pytest.approx(math.pi / 4)


def test_speed_limit_defaults_to_the_moving_step_per_tick():
    assert speed_limit(HOLONOMIC, 0.5, 0.25) == 2.0
    assert speed_limit(UNICYCLE, 0.5, 0.25) == 1.0


def test_ackermann_velocity_command_becomes_a_steering_angle():
    spec = kinematics_from_table({"kind": "ackermann", "wheelbase": 0.5, "max_steering": 30}, "r")
    moved = advance(spec, DriveState(0.0, 0.0, 0.0), 1.0, 0.5, 0.1, 1.0, None)
    assert moved.steering == pytest.approx(math.atan(0.25)) and moved.omega == pytest.approx(0.5)
    backwards = advance(spec, DriveState(0.0, 0.0, 0.0), -1.0, 0.5, 0.1, 1.0, None)
    assert backwards.steering == pytest.approx(-math.atan(0.25)) and backwards.omega == pytest.approx(0.5)
    tight = advance(spec, DriveState(0.0, 0.0, 0.0), 1.0, 100.0, 0.1, 1.0, None)
    assert tight.steering == pytest.approx(math.radians(30))  # clipped to the lock
    stopped = advance(spec, DriveState(0.0, 0.0, 0.0, 0.0, 0.0, 0.2), 0.0, 1.0, 0.1, 1.0, None)
    assert stopped.steering == 0.2 and (stopped.x, stopped.y, stopped.omega) == (0.0, 0.0, 0.0)  # cannot turn still
    # the speed limit leaves the commanded arc (ω/v) alone
    limited = advance(spec, DriveState(0.0, 0.0, 0.0), 3.0, 1.5, 0.1, 1.0, None)
    assert limited.v == 1.0 and limited.omega == pytest.approx(0.5)


def test_non_finite_commands_are_refused():
    for v, omega in [(math.nan, 0.0), (0.0, math.inf)]:
        with pytest.raises(ValueError, match="non-finite"):
            advance(UNICYCLE, DriveState(0.0, 0.0), v, omega, 0.1, 1.0, None)


# -- waypoints -----------------------------------------------------------------------------------------------------


def test_unicycle_turns_in_place_then_reaches_a_waypoint_5_m_behind():
    states = drive(UNICYCLE, DriveState(0.0, 0.0, 0.0), (-5.0, 0.3))
    end = states[-1]
    assert math.hypot(end.x + 5.0, end.y - 0.3) < 1e-3
    # a quarter turn at 90°/s with dt = 0.1 s takes ~10 ticks; before the waypoint is within 90° it stands still
    turning = [s for s in states[1:] if abs(s.v) == 0.0]
    assert 8 <= len(turning) <= 12 and all((s.x, s.y) == (0.0, 0.0) for s in turning)
    assert all(s.v >= 0 for s in states)
    # 5 m at 1 m/s is 50 ticks, the half turn 20; the controller turns and drives together once within 90°
    assert len(states) - 1 <= 70
    path = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in itertools.pairwise(states))
    assert path < 5.2


def test_unicycle_reverses_to_a_waypoint_behind():
    spec = kinematics_from_table({"kind": "unicycle", "max_speed": 1.0, "max_angular_speed": 90, "reverse": True}, "r")
    states = drive(spec, DriveState(0.0, 0.0, 0.0), (-5.0, 0.3))
    assert math.hypot(states[-1].x + 5.0, states[-1].y - 0.3) < 1e-3
    assert all(s.v <= 0 for s in states) and len(states) - 1 <= 55
    assert abs(states[-1].heading) < math.radians(10)  # it still faces away from where it went


def test_ackermann_reaches_a_waypoint_10_m_ahead_left_within_its_curvature():
    states = drive(CAR, DriveState(0.0, 0.0, 0.0), (6.0, 8.0))
    assert math.hypot(states[-1].x - 6.0, states[-1].y - 8.0) < 1e-3
    assert len(states) - 1 <= 110  # 10 m at 1 m/s is 100 ticks
    top = math.tan(math.radians(30)) / 0.5
    for s in states[1:]:
        assert s.v > 0 and abs(s.omega / s.v) <= top + 1e-12 and abs(s.steering) <= math.radians(30)


def test_ackermann_cannot_turn_in_place_and_takes_the_tightest_arc_behind():
    v, omega = toward_waypoint(CAR, DriveState(0.0, 0.0, 0.0), -3.0, 0.5, 0.1, 1.0)
    assert v == 1.0 and omega == pytest.approx(max_curvature(CAR))
    v, omega = toward_waypoint(CAR, DriveState(0.0, 0.0, 0.0), 0.0, -3.0, 0.1, 1.0)  # beside, on the right
    assert v == 1.0 and omega == pytest.approx(-max_curvature(CAR))
    states = drive(CAR, DriveState(0.0, 0.0, 0.0), (-5.0, 1.0))
    assert math.hypot(states[-1].x + 5.0, states[-1].y - 1.0) < 1e-3 and all(s.v > 0 for s in states[1:])


def test_ackermann_reverses_to_a_waypoint_behind():
    spec = kinematics_from_table({"kind": "ackermann", "wheelbase": 0.5, "reverse": True}, "r")
    states = drive(spec, DriveState(0.0, 0.0, 0.0), (-5.0, 1.0))
    assert math.hypot(states[-1].x + 5.0, states[-1].y - 1.0) < 1e-3
    assert all(s.v < 0 for s in states[1:]) and len(states) - 1 <= 60
    for s in states[1:]:
        assert abs(s.omega / s.v) <= max_curvature(spec) + 1e-12


@pytest.mark.parametrize("spec", [UNICYCLE, CAR], ids=["unicycle", "ackermann"])
def test_following_a_planners_one_tick_waypoints_settles_on_the_line(spec):
    """Waypoints one tick ahead on a line 30° off the heading: the robot ends on the line, along it (no zig-zag)."""
    direction, state = math.radians(30), DriveState(0.0, 0.0, 0.0)
    for _ in range(60):
        ahead = state.x * math.cos(direction) + state.y * math.sin(direction) + 0.1
        v, omega = toward_waypoint(spec, state, ahead * math.cos(direction), ahead * math.sin(direction), 0.1, 1.0)
        state = advance(spec, state, v, omega, 0.1, 1.0, None)
    off_line = -state.x * math.sin(direction) + state.y * math.cos(direction)
    assert abs(off_line) < 1e-5 and abs(state.heading - direction) < math.radians(0.01)


def test_waypoint_on_the_robot_or_a_holonomic_spec():
    assert toward_waypoint(UNICYCLE, DriveState(1.0, 2.0, 0.3), 1.0, 2.0, 0.1, 1.0) == (0.0, 0.0)
    assert toward_waypoint(CAR, DriveState(1.0, 2.0, 0.3), math.nan, 2.0, 0.1, 1.0) == (0.0, 0.0)
    with pytest.raises(ValueError, match="holonomic"):
        toward_waypoint(HOLONOMIC, DriveState(0.0, 0.0), 1.0, 0.0, 0.1, 1.0)


def test_unicycle_lands_on_a_straight_ahead_waypoint_in_one_tick():
    v, omega = toward_waypoint(UNICYCLE, DriveState(0.0, 0.0, 0.0), 0.07, 0.0, 0.1, 1.0)
    moved = advance(UNICYCLE, DriveState(0.0, 0.0, 0.0), v, omega, 0.1, 1.0, None)
    assert (moved.x, moved.y) == pytest.approx((0.07, 0.0), abs=1e-15)


# -- noise ---------------------------------------------------------------------------------------------------------

NOISY = kinematics_from_table(
    {"kind": "unicycle", "max_speed": 1.0, "speed_noise": 0.1, "turn_noise": 5, "max_angular_speed": 90}, "r"
)


def noisy_run(spec, seed, ticks=50):
    rng = np.random.default_rng(seed)
    state = DriveState(0.0, 0.0, 0.0)
    for _ in range(ticks):
        v, omega = toward_waypoint(spec, state, 4.0, 3.0, 0.1, 1.0)
        state = advance(spec, state, v, omega, 0.1, 1.0, rng)
    return state, rng


def test_noise_is_deterministic_with_a_seed_and_draws_two_normals_per_call():
    a, _ = noisy_run(NOISY, 5)
    b, _ = noisy_run(NOISY, 5)
    c, _ = noisy_run(NOISY, 6)
    assert a == b and a != c
    clean, _ = noisy_run(kinematics_from_table({"kind": "unicycle", "max_speed": 1.0, "max_angular_speed": 90}, "r"), 5)
    assert math.hypot(a.x - clean.x, a.y - clean.y) > 1e-3  # the noise does something
    _, used = noisy_run(NOISY, 5, ticks=7)
    expected = np.random.default_rng(5)
    expected.standard_normal(14)
    assert used.bit_generator.state == expected.bit_generator.state
    # and what it does is the documented formula: v·max(0, 1 + σv·n1), ω + σω·n2
    rng, draws = np.random.default_rng(9), np.random.default_rng(9).standard_normal(2)
    moved = advance(NOISY, DriveState(0.0, 0.0, 0.0), 0.5, 0.2, 0.1, 1.0, rng)
    assert moved.v == pytest.approx(0.5 * (1 + 0.1 * draws[0]))
    assert moved.omega == pytest.approx(0.2 + math.radians(5) * draws[1])


def test_noise_on_a_car_turns_it_with_its_noisy_speed():
    spec = kinematics_from_table({"kind": "ackermann", "wheelbase": 0.5, "speed_noise": 0.2}, "r")
    rng, draws = np.random.default_rng(4), np.random.default_rng(4).standard_normal(2)
    moved = advance(spec, DriveState(0.0, 0.0, 0.0), 1.0, 0.5, 0.1, 1.0, rng)
    assert moved.v == pytest.approx(max(0.0, 1 + 0.2 * draws[0]))
    assert moved.omega == pytest.approx(moved.v * math.tan(moved.steering) / 0.5)


@pytest.mark.parametrize("spec", [UNICYCLE, CAR, HOLONOMIC], ids=["unicycle", "ackermann", "holonomic"])
def test_zero_noise_consumes_nothing(spec):
    rng = np.random.default_rng(1)
    before = rng.bit_generator.state
    state = DriveState(0.0, 0.0, 0.0)
    for _ in range(20):
        state = advance(spec, state, 0.7, 0.3, 0.1, 1.0, rng)
    assert rng.bit_generator.state == before


def test_noise_without_a_generator_is_an_error():
    with pytest.raises(ValueError, match="random generator"):
        advance(NOISY, DriveState(0.0, 0.0), 0.5, 0.0, 0.1, 1.0, None)


# -- configuration -------------------------------------------------------------------------------------------------


def test_tables_to_specs_in_radians():
    assert kinematics_from_table(None, "r") is HOLONOMIC and kinematics_from_table({}, "r") == HOLONOMIC
    assert kinematics_from_table({"kind": "holonomic", "max_speed": 2}, "r") == KinematicsSpec(max_speed=2.0)
    spec = kinematics_from_table(
        {
            "kind": "unicycle",
            "max_speed": 1,
            "max_angular_speed": 90,
            "max_angular_acceleration": 180,
            "turn_noise": 2,
            "speed_noise": 0.05,
            "reverse": True,
        },
        "r",
    )
    assert spec.max_angular_speed == pytest.approx(math.pi / 2)
    assert spec.max_angular_acceleration == pytest.approx(math.pi)
    assert spec.turn_noise == pytest.approx(math.radians(2)) and spec.speed_noise == 0.05 and spec.reverse
    car = kinematics_from_table({"kind": "ackermann", "wheelbase": 0.5, "max_steering_rate": 45}, "r")
    assert car.max_steering == DEFAULT_MAX_STEERING and car.max_steering_rate == pytest.approx(math.pi / 4)


def test_a_spec_built_in_code_keeps_the_kind_rules():
    assert KinematicsSpec(kind="ackermann", wheelbase=1.0).max_steering == DEFAULT_MAX_STEERING
    for kwargs in [
        {"kind": "bike"},
        {"kind": "ackermann"},
        {"kind": "unicycle", "wheelbase": 1.0},
        {"kind": "holonomic", "speed_noise": 0.1},
        {"kind": "unicycle", "max_speed": 0.0},
        {"kind": "ackermann", "wheelbase": 1.0, "max_steering": math.pi / 2},
    ]:
        with pytest.raises(ValueError):
            KinematicsSpec(**kwargs)


BAD_TABLES = [
    ({"kind": "bike"}, "robots[2].kinematics.kind: expected one of 'holonomic', 'unicycle', 'ackermann', got 'bike'"),
    ({"kind": 3}, "robots[2].kinematics.kind: expected one of"),
    ({"kind": "unicycle", "wheelbase": 0.5}, 'robots[2].kinematics.wheelbase: only for kind = "ackermann"'),
    ({"wheelbase": 0.5}, 'robots[2].kinematics.wheelbase: only for kind = "ackermann"'),
    ({"kind": "ackermann", "wheelbase": 1, "max_angular_speed": 90}, 'max_angular_speed: only for kind = "unicycle"'),
    ({"max_acceleration": 1}, 'robots[2].kinematics.max_acceleration: only for kind = "unicycle" or "ackermann"'),
    ({"reverse": True}, 'robots[2].kinematics.reverse: only for kind = "unicycle" or "ackermann"'),
    ({"speed_noise": 0.1}, 'robots[2].kinematics.speed_noise: only for kind = "unicycle" or "ackermann"'),
    ({"kind": "unicycle", "max_steering_rate": 10}, 'max_steering_rate: only for kind = "ackermann"'),
    ({"max_speed": -1}, "robots[2].kinematics.max_speed: must be > 0, got -1.0"),
    ({"max_speed": 0}, "robots[2].kinematics.max_speed: must be > 0, got 0.0"),
    ({"kind": "unicycle", "max_angular_speed": 0}, "robots[2].kinematics.max_angular_speed: must be > 0, got 0.0"),
    ({"kind": "unicycle", "max_acceleration": -2}, "robots[2].kinematics.max_acceleration: must be > 0, got -2.0"),
    ({"kind": "unicycle", "max_angular_acceleration": 0}, "max_angular_acceleration: must be > 0, got 0.0"),
    ({"kind": "ackermann", "wheelbase": 0}, "robots[2].kinematics.wheelbase: must be > 0, got 0.0"),
    ({"kind": "ackermann", "wheelbase": 1, "max_steering_rate": -5}, "max_steering_rate: must be > 0, got -5.0"),
    ({"kind": "ackermann", "wheelbase": 1, "max_steering": 90}, "max_steering: must be > 0 and < 90 (degrees), got 90"),
    ({"kind": "ackermann", "wheelbase": 1, "max_steering": 120}, "max_steering: must be > 0 and < 90 (degrees)"),
    ({"kind": "ackermann", "wheelbase": 1, "max_steering": 0}, "max_steering: must be > 0 and < 90 (degrees), got 0.0"),
    ({"kind": "ackermann"}, 'robots[2].kinematics.wheelbase: missing required key (metres, for kind = "ackermann")'),
    ({"kind": "unicycle", "speed_noise": -0.1}, "robots[2].kinematics.speed_noise: must be >= 0, got -0.1"),
    ({"kind": "unicycle", "turn_noise": -1}, "robots[2].kinematics.turn_noise: must be >= 0, got -1.0"),
    ({"max_sped": 1}, "robots[2].kinematics.max_sped: unknown key; did you mean 'max_speed'?"),
    ({"kind": "unicycle", "wheel_base": 1}, "robots[2].kinematics.wheel_base: unknown key; did you mean 'wheelbase'?"),
    ({"turn_nosie": 1}, "robots[2].kinematics.turn_nosie: unknown key; did you mean 'turn_noise'?"),
    ({"colour": "red"}, "robots[2].kinematics.colour: unknown key (known: kind, max_speed"),
    ({"max_speed": "fast"}, "robots[2].kinematics.max_speed: expected a number, got string 'fast'"),
    ({"max_speed": True}, "robots[2].kinematics.max_speed: expected a number, got boolean True"),
    ({"kind": "unicycle", "max_angular_speed": [90]}, "max_angular_speed: expected a number, got array [90]"),
    ({"kind": "ackermann", "wheelbase": "1m"}, "robots[2].kinematics.wheelbase: expected a number, got string '1m'"),
    ({"kind": "unicycle", "max_speed": math.inf}, "robots[2].kinematics.max_speed: expected a finite number, got inf"),
    ({"kind": "unicycle", "max_speed": math.nan}, "robots[2].kinematics.max_speed: expected a finite number, got nan"),
    ({"kind": "unicycle", "reverse": "yes"}, "robots[2].kinematics.reverse: expected true or false, got 'yes'"),
    ({"kind": "unicycle", "reverse": 1}, "robots[2].kinematics.reverse: expected true or false, got 1"),
]


@pytest.mark.parametrize(("table", "expected"), BAD_TABLES, ids=[str(t) for t, _ in BAD_TABLES])
def test_bad_tables_give_one_line_naming_the_field(table, expected):
    with pytest.raises(ConfigError) as info:
        kinematics_from_table(table, "robots[2].kinematics")
    message = str(info.value)
    assert "\n" not in message and expected in message
    assert message.startswith("robots[2].kinematics")


def test_a_non_table_is_refused():
    with pytest.raises(ConfigError, match=r"^robots\[0\]\.kinematics: expected a table, got str$"):
        kinematics_from_table("unicycle", "robots[0].kinematics")
