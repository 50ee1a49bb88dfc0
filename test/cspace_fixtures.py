"""Analytic C-spaces for the roadmap and RRT-Connect tests: box obstacles with known free
space, and straight segments checked against them."""
from __future__ import annotations

import numpy as np

# 2-D: a wall in the middle with gaps at the top and bottom.
WALL = (np.array([-0.15, -0.7]), np.array([0.15, 0.7]))


def valid_2d(q):
    lo, hi = WALL
    return not bool(np.all(q >= lo) & np.all(q <= hi))


def segment_valid(valid, a, b, step=0.005):
    n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
    return all(valid(a + (b - a) * t) for t in np.linspace(0.0, 1.0, n + 1))


# 7-D: a slab in joints 0 and 1, free in the others.
def valid_7d(q):
    return not (abs(q[0]) < 0.3 and abs(q[1]) < 1.0)


LO2, HI2 = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
LO7, HI7 = -1.5 * np.ones(7), 1.5 * np.ones(7)
SEEDS2 = [np.array([-0.8, 0.0]), np.array([0.8, 0.0]), np.array([0.5, 0.95])]


def wall_with_gap(step: float = 0.01):
    """edge_valid in [0, 1]^2 with a wall at x in [0.45, 0.55] except a gap at y in [0.8, 0.9]."""
    calls = []

    def free(q: np.ndarray) -> bool:
        return not (0.45 <= q[0] <= 0.55 and not 0.8 <= q[1] <= 0.9)

    def edge_valid(a: np.ndarray, b: np.ndarray) -> bool:
        calls.append(1)
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step)))
        return all(free(a + (b - a) * i / n) for i in range(n + 1))

    return edge_valid, free, calls
