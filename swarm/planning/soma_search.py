"""SOMA AllToOne (Zelinka 2004; Diep et al. 2019, eqs. 2-4) over a disk of the plane.

Points are complex numbers ``x + iy`` relative to the disk's centre, so one numpy call handles both
coordinates. The optimiser is generic: it minimises any vectorised ``cost(z) -> ndarray`` of the same shape.

Rules (documented in docs/method.md):
- Initial population (eq. 2): ``Pos_i = centre + U(-1, 1) * Pos_max`` per axis with ``Pos_max = radius``,
  then projected radially onto the disk.
- Every migration, the leader is the best individual and stays fixed during that migration (AllToOne).
- Each individual jumps toward the leader at ``t = Step, 2*Step, ... <= PathLength`` (eq. 4). The PRT vector
  (eq. 3) is redrawn at every jump; when it comes out all zeros, one dimension chosen at random is set to 1,
  so no jump is wasted in place. The joint law of that rule is drawn with one 16-bit uniform per jump.
- A jump that lands outside the disk (the moving step) is projected radially back onto its boundary, so every
  evaluated candidate is a reachable waypoint.
- Each individual moves to the best point of its path (or stays where it is if none is better).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from swarm.planning.kernel import compiled_kernel

__all__ = ["SomaResult", "SomaSettings", "jump_lengths", "soma_map", "soma_minimize"]

Cost = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SomaSettings:
    pop_size: int = 40
    migrations: int = 10
    path_length: float = 2.7
    prt: float = 0.1
    step: float = 0.11


@dataclass
class SomaResult:
    best: complex  # relative to the centre
    best_cost: float
    population: np.ndarray  # final population, complex, relative to the centre
    evaluations: int


def jump_lengths(settings: SomaSettings) -> np.ndarray:
    """t = Step, 2*Step, ... up to PathLength inclusive (24 jumps for Table 3)."""
    count = int(np.floor(settings.path_length / settings.step + 1e-9))
    return settings.step * np.arange(1, count + 1, dtype=float)


UNIFORM_LEVELS = 1 << 16  # a PRT draw is a 16-bit uniform: four per 64-bit output of the generator


def uniform16(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniform integers in [0, 65536): a quarter of the generator's work of as many doubles (docs/method.md)."""
    count = math.prod(shape)  # not np.prod: its dispatch costs more than the draw of a plan's uniforms
    return rng.bit_generator.random_raw((count + 3) // 4).view(np.uint16)[:count].reshape(shape)


@lru_cache(maxsize=16)
def prt_thresholds(prt: float) -> tuple[int, int]:
    """A jump's 16-bit uniform u sets x when u < first, y when u < second or u >= first: one random axis when the
    PRT vector would be all zeros. The law is exact to 1/65536 (both axes 655/65536 = 0.009995 at PRT 0.1,
    instead of 0.01)."""
    p_both = prt * prt
    p_x_only = prt * (1.0 - prt) + 0.5 * (1.0 - prt) ** 2  # x alone, or all-zero resolved to x
    return round((p_both + p_x_only) * UNIFORM_LEVELS), round(p_both * UNIFORM_LEVELS)


def _prt_masks(u: np.ndarray, prt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis PRT masks from one 16-bit uniform per jump (:func:`prt_thresholds`)."""
    x_below, both_below = prt_thresholds(prt)
    mask_x = u < x_below
    return mask_x, (u < both_below) | ~mask_x


@lru_cache(maxsize=16)
def _layout(settings: SomaSettings, dtype: type) -> tuple[np.ndarray, np.ndarray]:
    """Per-settings constants of a plan: the jump lengths, and the flat index of each path's first jump."""
    t = jump_lengths(settings).astype(dtype)
    return t, np.arange(settings.pop_size) * t.size


def soma_minimize(
    cost: Cost, radius: float, settings: SomaSettings, rng: np.random.Generator, dtype: type = np.float32
) -> SomaResult:
    """Minimise ``cost`` over the disk |z| <= radius (z complex, relative to the centre).

    ``cost`` receives a 1-D complex array (``complex64`` for the default float32 ``dtype``) and returns
    one value per point. Coordinates are relative to the disk's centre, so single precision keeps
    micrometre resolution while halving memory traffic in the hot loop.
    """
    pop_size, migrations = settings.pop_size, settings.migrations
    t, flat_rows = _layout(settings, dtype)
    n_jumps = t.size
    complex_type = np.complex64 if dtype == np.float32 else np.complex128
    init, uniforms = _draws(settings, rng)
    mask_x, mask_y = _prt_masks(uniforms, settings.prt)
    step_x = np.multiply(mask_x, t, dtype=dtype)  # t_k * PRTVector_x, (M, P, J)
    step_y = np.multiply(mask_y, t, dtype=dtype)

    population = (radius * (init[:, 0] + 1j * init[:, 1])).astype(complex_type)
    _project(population, radius, np.empty(pop_size, dtype=dtype))
    fitness = np.array(cost(population))  # a copy: a cost function may reuse its output buffer
    evaluations = pop_size
    candidates = np.empty((pop_size, n_jumps), dtype=complex_type)
    flat = candidates.reshape(-1)
    magnitude = np.empty(flat.shape, dtype=dtype)
    for m in range(migrations):
        delta = population[int(fitness.argmin())] - population  # toward the leader, (P,)
        np.add(population.real[:, None], delta.real[:, None] * step_x[m], out=candidates.real)
        np.add(population.imag[:, None], delta.imag[:, None] * step_y[m], out=candidates.imag)
        _project(flat, radius, magnitude)
        values = cost(flat)
        evaluations += values.size
        best = flat_rows + values.reshape(pop_size, n_jumps).argmin(axis=1)  # flat index of each path's best
        best_values = values[best]
        population = np.where(best_values < fitness, flat[best], population)
        np.minimum(best_values, fitness, out=fitness)
    best = int(fitness.argmin())
    return SomaResult(complex(population[best]), float(fitness[best]), population, evaluations)


def _draws(settings: SomaSettings, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Every random number of a plan, in this order, in two calls (cheaper than many small draws, and the stream stays
    the same whatever the cost function does): the initial population in [-1, 1]² (P, 2), and one 16-bit uniform
    per jump (M, P, J) that :func:`prt_thresholds` turns into its PRT vector."""
    _, _, shape = _kernel_layout(settings)
    return rng.uniform(-1.0, 1.0, size=(settings.pop_size, 2)), uniform16(rng, shape)


def soma_map(terms, radius: float, settings: SomaSettings, rng: np.random.Generator) -> SomaResult:
    """:func:`soma_minimize` of the imaginary map :func:`swarm.planning.fitness.map_cost` with ``terms``, by the
    compiled kernel (:mod:`swarm.planning.soma_kernel`): the same algorithm and random stream, float32."""
    t, thresholds, _ = _kernel_layout(settings)
    init, uniforms = _draws(settings, rng)
    x, y, fitness = compiled_kernel().soma_plan(init, uniforms, t, thresholds, float(radius), terms.kernel_terms())
    population = np.empty(settings.pop_size, dtype=np.complex64)
    population.real, population.imag = x, y
    best = int(fitness.argmin())
    return SomaResult(complex(population[best]), float(fitness[best]), population, settings.pop_size + uniforms.size)


@lru_cache(maxsize=16)
def _kernel_layout(settings: SomaSettings) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int]]:
    """Per-settings constants of a plan: jump lengths (float32, the kernel's), PRT thresholds, the shape of its
    uniforms."""
    t, _ = _layout(settings, np.float32)
    thresholds = np.array(prt_thresholds(settings.prt), dtype=np.int64)
    return t, thresholds, (settings.migrations, settings.pop_size, t.size)


def _project(z: np.ndarray, radius: float, scratch: np.ndarray) -> None:
    """Radially project points onto the disk |z| <= radius, in place; ``scratch`` (real, same shape) takes the
    magnitudes."""
    np.abs(z, out=scratch)
    np.maximum(scratch, radius, out=scratch)
    np.divide(radius, scratch, out=scratch)
    z *= scratch
