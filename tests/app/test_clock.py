"""The command's clock: ``mtusp`` budgets count from the process's start."""

import subprocess
import sys
import time


def test_process_started_is_the_process_start_not_the_call():
    """A process that waits 0.4 s before asking sees its start at least 0.4 s back, and not long before."""
    code = ("import time; time.sleep(0.4); from mtusp.app.clock import process_started; "
            "print(time.monotonic() - process_started())")
    t = time.monotonic()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    wall = time.monotonic() - t
    age = float(out.stdout)
    assert 0.4 <= age <= wall + 0.02, (age, wall)  # a clock tick (10 ms) of rounding either way


def test_the_plan_command_counts_its_budget_from_the_process_start(tmp_path):
    """``python -m mtusp plan --seconds T``: the plan's clock (its ``seconds`` in the JSON) includes the
    interpreter's start and the imports, so it is within a little of the whole command's wall time."""
    import json

    out = tmp_path / "p.json"
    t = time.monotonic()
    subprocess.run([sys.executable, "-m", "mtusp", "plan", "random-32-32-10", "--range", "8", "--start", "1.5,0.5",
                    "--seconds", "1.5", "--out", str(out), "--quiet"], check=True, capture_output=True, timeout=120)
    wall = time.monotonic() - t
    seconds = json.loads(out.read_text())["stats"]["seconds"]
    imports = float(subprocess.run([sys.executable, "-c", "import time; t = time.monotonic(); import mtusp.app.plan; "
                                    "print(time.monotonic() - t)"], capture_output=True, text=True,
                                   check=True).stdout)
    # counted from the call instead, the plan's clock would miss the imports (and the interpreter's start)
    assert wall - seconds < imports, (wall, seconds, imports)
