"""The generalized distance transform equals a brute-force maximum on random inputs."""

import numpy as np
import pytest

from agents.gesturer.perception.gdt import (
    bounded_gdt_2d,
    displacement_bound,
    gdt_1d,
    gdt_2d,
    lower_envelope_1d,
    windowed_1d,
)


def brute_1d(values, quad, lin, radius=None):
    n = values.shape[1]
    d = np.arange(n)[None, :] - np.arange(n)[:, None]  # d[p, q] = q - p
    total = values[:, None, :] - quad[:, None, None] * d[None] ** 2 - lin[:, None, None] * d[None]
    if radius is not None:
        total = np.where(np.abs(d)[None] <= radius, total, -np.inf)
    return total.max(axis=2), total.argmax(axis=2)


def brute_2d(maps, quad, lin, radius=None):
    batch, h, w = maps.shape
    out = np.empty(maps.shape)
    for b in range(batch):
        qy, qx = np.mgrid[0:h, 0:w]
        for py in range(h):
            for px in range(w):
                dy, dx = qy - py, qx - px
                cost = quad[b, 0] * dy**2 + lin[b, 0] * dy + quad[b, 1] * dx**2 + lin[b, 1] * dx
                total = maps[b] - cost
                if radius is not None:
                    total = np.where((np.abs(dy) <= radius) & (np.abs(dx) <= radius), total, -np.inf)
                out[b, py, px] = total.max()
    return out


def achieved(values, quad, lin, winner):
    n = values.shape[1]
    d = winner - np.arange(n)[None, :]
    return np.take_along_axis(values, winner, axis=1) - quad[:, None] * d**2 - lin[:, None] * d


@pytest.mark.parametrize("seed", range(30))
def test_1d_transforms_equal_brute_force(seed):
    rng = np.random.default_rng(seed)
    rows, n = int(rng.integers(1, 7)), int(rng.integers(1, 40))
    values = rng.normal(size=(rows, n)) * rng.uniform(0.1, 20.0)
    quad = rng.uniform(0.005, 3.0, rows)
    lin = rng.normal(size=rows)
    expected, _ = brute_1d(values, quad, lin)
    for best, winner in (
        lower_envelope_1d(values, quad, lin),
        windowed_1d(values, quad, lin, displacement_bound(values, quad, lin)),
        gdt_1d(values, quad, lin),
    ):
        np.testing.assert_allclose(best, expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(achieved(values, quad, lin, winner), expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", range(8))
def test_2d_transforms_equal_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    batch, h, w = int(rng.integers(1, 4)), int(rng.integers(1, 9)), int(rng.integers(1, 9))
    maps = rng.normal(size=(batch, h, w)) * 3
    quad = rng.uniform(0.01, 2.0, (batch, 2))
    lin = rng.normal(size=(batch, 2)) * 0.5
    best, row, col = gdt_2d(maps, quad, lin)
    np.testing.assert_allclose(best, brute_2d(maps, quad, lin), rtol=1e-9, atol=1e-9)
    b = np.arange(batch)[:, None, None]
    py, px = np.mgrid[0:h, 0:w]
    dy, dx = row - py, col - px
    value = maps[b, row, col] - (
        quad[:, 0, None, None] * dy**2
        + lin[:, 0, None, None] * dy
        + quad[:, 1, None, None] * dx**2
        + lin[:, 1, None, None] * dx
    )
    np.testing.assert_allclose(value, best, rtol=1e-9, atol=1e-9)
    bounded, _, _ = bounded_gdt_2d(maps, quad, lin, 2)
    np.testing.assert_allclose(bounded, brute_2d(maps, quad, lin, radius=2), rtol=1e-9, atol=1e-9)


def test_nonpositive_quadratic_cost_is_rejected():
    with pytest.raises(ValueError, match="> 0"):
        lower_envelope_1d(np.zeros((1, 3)), np.array([0.0]), np.array([0.0]))
