"""swarm run's updating line: what it folds from the run's messages, and what it says."""

import io

from swarm.process.live_progress import CLEAR, REDRAW_EVERY, LiveLine, Tally, progress_line
from swarm.protocol import Event, RobotState, State, Status


def state(tick: int, statuses=("active", "active"), events=()) -> State:
    robots = [
        RobotState(id=f"r{i}", position=[0.0, float(i)], radius=0.5, status=s, clearance=None, target_distance=None)
        for i, s in enumerate(statuses)
    ]
    return State(tick=tick, time=tick * 0.1, robots=robots, obstacles=[], targets=[], events=list(events))


def collision(robot: str, other: str) -> Event:
    return Event(kind="collision", robot=robot, other=other)


def test_collisions_are_counted_as_the_report_counts_them():
    tally = Tally(max_ticks=100, robots=2)
    tally = tally.with_state(state(1, events=[collision("r0", "rock"), collision("r0", "robot:r1")]), now=0.0)
    tally = tally.with_state(state(2, events=[collision("r1", "wall-3"), Event(kind="detect", robot="r0")]), now=0.1)
    assert (tally.obstacle_collisions, tally.robot_collisions) == (2, 1)


def test_caught_robots_and_the_tick_come_from_the_newest_state():
    tally = Tally(max_ticks=100, robots=2).with_state(state(7, ("caught", "active")), now=0.0)
    assert (tally.tick, tally.caught, tally.robots, tally.phase) == (7, 1, 2, "running")
    assert progress_line(tally) == "tick 7/100 · caught 1/2 · collisions: 0 obstacle, 0 robot–robot · - ticks/s"


def test_ticks_per_second_over_the_last_window():
    tally = Tally(max_ticks=100, robots=2)
    for tick in range(11):  # 10 ticks a second
        tally = tally.with_state(state(tick), now=tick * 0.1)
    assert abs(tally.ticks_per_s - 10.0) < 1e-9
    assert progress_line(tally).endswith("· 10.0 ticks/s")


def test_waiting_until_the_first_tick():
    assert progress_line(Tally(max_ticks=5, robots=3)) == "waiting for 3 robot(s) to join"
    status = Status(phase="ended", tick=5, max_ticks=5, joined=[], robots=["a", "b", "c"], outcome="caught")
    assert Tally(robots=3).with_status(status).max_ticks == 5


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_frames_are_throttled_and_the_last_stays_on_its_line():
    out, clock = io.StringIO(), Clock()
    line = LiveLine(out, Tally(max_ticks=10, robots=2), clock=clock)
    line.redraw()
    clock.now += REDRAW_EVERY / 2
    line.redraw()  # too soon: no frame
    assert out.getvalue().count(CLEAR) == 1
    clock.now += REDRAW_EVERY
    line._fold(State, b"not json")  # a payload that is no state changes nothing
    line.redraw()
    line.print_above("[world] running", out)
    line.close()
    line.close()
    text = out.getvalue()
    assert text.endswith("waiting for 2 robot(s) to join\n") and text.count("\n") == 2
    assert "[world] running\nwaiting for 2 robot(s) to join" in text
