"""The movement rule written out, as the tests' reference: 8 neighbours, a diagonal needs both sides free."""

import math

import numpy as np


def legal_moves(free: np.ndarray, r: int, c: int):
    """(r2, c2, length in cells) of every move from free cell (r, c)."""
    h, w = free.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r2, c2 = r + dr, c + dc
            if (dr, dc) == (0, 0) or not (0 <= r2 < h and 0 <= c2 < w) or not free[r2, c2]:
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            yield r2, c2, (math.sqrt(2) if dr and dc else 1.0)
