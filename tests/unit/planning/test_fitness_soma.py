import numpy as np
import pytest

from swarm.planning.fitness import MapTerms, hills, imaginary_map, map_cost
from swarm.planning.soma_search import SomaSettings, _prt_masks, jump_lengths, soma_minimize, uniform16

TABLE3 = SomaSettings(pop_size=40, migrations=10, path_length=2.7, prt=0.1, step=0.11)


def terms_for(centres, radii, *, target=(20.0, 5.0), c=1.0, b=2.0, alpha=1.0, margin=0.1, penalty=1000.0, reach=0.4):
    return MapTerms.relative_to(
        np.zeros(2),
        target=np.array(target),
        centres=np.asarray(centres, float).reshape(-1, 2),
        radii=np.asarray(radii, float),
        c=c,
        robot_radius=0.8,
        alpha=alpha,
        b=b,
        margin=margin,
        penalty=penalty,
        reach=reach,
    )


def test_eq1_by_hand():
    # one obstacle 3 m to the east, radius 1, robot radius 0.8 -> gap at the origin = 3 - 1 - 0.8 = 1.2
    value = imaginary_map(
        np.zeros(2),
        target=np.array([0.0, 4.0]),
        centres=[[3.0, 0.0]],
        radii=[1.0],
        c=2.0,
        alpha=0.5,
        b=1.5,
        robot_radius=0.8,
    )
    assert value == pytest.approx(0.5 * 4.0 + (2.0 + 1.0) / (1.5 + 1.2**2))


def test_hills_clip_inside_contact_and_vanish_without_obstacles():
    assert hills(np.zeros((3, 2)), np.zeros((0, 2)), np.zeros(0), 1.0, 2.0, 0.8).tolist() == [0.0, 0.0, 0.0]
    inside = hills(np.array([[0.5, 0.0]]), [[0.0, 0.0]], [1.0], 1.0, 2.0, 0.8)
    assert inside[0] == pytest.approx((1.0 + 1.0) / 2.0)


def test_map_cost_equals_eq1_outside_margin():
    rng = np.random.default_rng(3)
    centres = np.array([[2.5, 0.5], [-0.5, 3.0], [0.0, -4.0]])
    radii = np.array([1.0, 1.2, 0.7])
    terms = terms_for(centres, radii)
    z = (rng.uniform(-0.4, 0.4, 200) + 1j * rng.uniform(-0.4, 0.4, 200)).astype(np.complex64)
    points = np.stack([z.real, z.imag], axis=1).astype(float)
    expected = imaginary_map(
        points, target=np.array([20.0, 5.0]), centres=centres, radii=radii, c=1.0, alpha=1.0, b=2.0, robot_radius=0.8
    )
    np.testing.assert_allclose(map_cost(z, terms), expected, rtol=2e-5)


def test_margin_penalty_is_steep_and_only_for_reachable_bodies():
    # obstacle surface 0.2 m from the robot's surface: candidates toward it go below the 0.1 m margin
    terms = terms_for([[2.0, 0.0], [0.0, 3.5]], [1.0, 1.0])
    assert terms.guards == 1
    toward = np.array([0.3 + 0j], dtype=np.complex64)
    away = np.array([-0.3 + 0j], dtype=np.complex64)
    assert map_cost(toward, terms)[0] - map_cost(away, terms)[0] > 100.0


def test_walls_penalise_leaving_bounds():
    terms = MapTerms.relative_to(
        np.array([0.9, 5.0]),
        target=np.array([-10.0, 5.0]),
        centres=np.zeros((0, 2)),
        radii=np.zeros(0),
        c=1.0,
        robot_radius=0.8,
        alpha=1.0,
        b=2.0,
        penalty=1000.0,
        bounds=(0.0, 0.0, 10.0, 10.0),
        reach=0.3,
    )
    left = np.array([-0.3 + 0j, -0.05 + 0j], dtype=np.complex64)
    cost = map_cost(left, terms)
    assert cost[0] > cost[1] + 100  # crossing x = 0.8 costs far more than the 0.25 m it gains


def test_jump_lengths_table3():
    t = jump_lengths(TABLE3)
    assert len(t) == 24 and t[0] == pytest.approx(0.11) and t[-1] == pytest.approx(2.64)


def test_prt_vector_law():
    u = uniform16(np.random.default_rng(0), (200_000,))
    mx, my = _prt_masks(u, 0.1)
    assert not (~mx & ~my).any()  # never all zeros
    both = (mx & my).mean()
    assert both == pytest.approx(0.01, abs=0.002)
    assert mx.mean() == pytest.approx(0.505, abs=0.005) and my.mean() == pytest.approx(0.505, abs=0.005)


def quadratic(center):
    c = np.complex64(center)
    return lambda z: np.abs(z - c) ** 2


@pytest.mark.parametrize("seed", range(5))
def test_soma_never_leaves_the_disk(seed):
    rng = np.random.default_rng(seed)
    result = soma_minimize(quadratic(5 + 5j), 0.3, TABLE3, rng)
    assert abs(result.best) <= 0.3 * (1 + 1e-6)
    assert np.all(np.abs(result.population) <= 0.3 * (1 + 1e-6))


def test_soma_finds_the_constrained_optimum():
    result = soma_minimize(quadratic(3 + 4j), 0.3, TABLE3, np.random.default_rng(1))
    assert result.best == pytest.approx(0.3 * (0.6 + 0.8j), abs=0.01)
    inside = soma_minimize(quadratic(0.1 - 0.05j), 0.3, TABLE3, np.random.default_rng(1))
    assert inside.best == pytest.approx(0.1 - 0.05j, abs=0.01)
    assert result.evaluations == 40 + 10 * 40 * 24


def test_soma_improves_on_random_sampling():
    # a rugged cost: eq. (1) with three hills between the robot and the target
    terms = terms_for(
        [[1.4, 0.2], [1.2, -1.5], [-0.6, 1.6]], [0.5, 0.6, 0.4], target=(10.0, 0.0), margin=0.0, penalty=0.0
    )
    wins = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        soma = soma_minimize(lambda z: map_cost(z, terms), 0.4, TABLE3, rng).best_cost
        r = 0.4 * np.sqrt(rng.random(40))
        angle = rng.uniform(0, 2 * np.pi, 40)
        random_best = map_cost((r * np.exp(1j * angle)).astype(np.complex64), terms).min()
        wins += soma <= random_best
    assert wins == 20


def test_same_seed_same_result_different_seed_different_population():
    cost = quadratic(2 - 1j)
    a = soma_minimize(cost, 0.3, TABLE3, np.random.default_rng(42))
    b = soma_minimize(cost, 0.3, TABLE3, np.random.default_rng(42))
    c = soma_minimize(cost, 0.3, TABLE3, np.random.default_rng(43))
    assert a.best == b.best and np.array_equal(a.population, b.population)
    assert not np.array_equal(a.population, c.population)


def test_far_hills_to_second_order_match_the_exact_map():
    rng = np.random.default_rng(5)
    centres = np.array([[3.0, 0.5], [-2.0, 2.8], [0.3, -3.6], [2.5, 2.5]])
    radii = np.array([0.6, 0.8, 0.5, 0.7])
    kwargs = dict(
        target=np.array([20.0, 5.0]), centres=centres, radii=radii, c=1.0, robot_radius=0.5, alpha=1.0, b=2.0, reach=0.3
    )
    exact = MapTerms.relative_to(np.zeros(2), **kwargs)
    smooth = MapTerms.relative_to(np.zeros(2), smooth_beyond=1.0, **kwargs)
    assert (
        len(smooth.anchors) == smooth.bodies_from and len(exact.anchors) - exact.bodies_from == 4
    )  # all four are far: folded into one quadratic
    z = (rng.uniform(-0.3, 0.3, 500) + 1j * rng.uniform(-0.3, 0.3, 500)).astype(np.complex64)
    difference = map_cost(z, smooth) - map_cost(z, exact)
    difference -= difference.mean()  # the constant part of the expansion does not matter to SOMA
    assert np.abs(difference).max() < 2e-3  # third-order remainder over a 0.3 m disc
