"""A warehouse-like ROS map (issue 21): 50 x 30 m at 3 cm cells, shelves with aisles and dead ends.

    python tools/warehouse_map.py OUT_DIR [--resolution 0.03]

writes ``OUT_DIR/warehouse.pgm`` and ``OUT_DIR/warehouse.yaml`` (origin -1, -1: the map frame's
(0, 0) is 1 m in from the lower-left corner, where the rovers stand). The layout is
:func:`tests.sitl.drive.warehouse_blocked`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.sitl.drive import write_warehouse  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--resolution", type=float, default=0.03, help="cell size in metres (default 0.03)")
    args = ap.parse_args(argv)
    print(write_warehouse(args.out_dir, args.resolution))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
