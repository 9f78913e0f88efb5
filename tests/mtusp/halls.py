"""Small maps the car tests share."""

import numpy as np

from mtusp.area import Area


def hall_with_a_slit() -> Area:
    """12 x 10 m (0.25 m cells), a wall 1 m thick across it open 3 m at its east end, and through the
    wall a slit one cell wide with two right-angled bends (the skid rover's short way)."""
    free = np.ones((40, 48), dtype=bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    free[18:22, 0:36] = False
    free[18:20, 12] = True
    free[19, 12:21] = True
    free[19:22, 20] = True
    return Area(free, 0.25)
