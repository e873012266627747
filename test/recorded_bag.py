"""One short recorded run shared by the report and sound tests.

4 s of the launch / brake / slalom programme in a composed graph (a launch
in first, the shift to second with wheelspin), recorded once per test
session -- also across pytest-xdist workers, which each run module fixtures
of their own: the bag goes into the run's common temporary directory under
a lock file, and the first worker to get there builds it.
"""

import fcntl
import os
import shutil
from pathlib import Path

DURATION_S = 4.0


def shared_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.getbasetemp()
    return root.parent if os.environ.get("PYTEST_XDIST_WORKER") else root


def once(tmp_path_factory, name: str, build) -> Path:
    """``shared_dir/name``, made by ``build(path)`` unless a complete one
    (``name.done`` beside it) exists; serialised by ``name.lock``."""
    root = shared_dir(tmp_path_factory)
    path, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            if path.exists():
                shutil.rmtree(path)
            build(path)
            done.touch()
    return path


def launch_bag(tmp_path_factory) -> Path:
    def build(path):
        from car_sim.launch import GraphConfig, run_composed

        run_composed(GraphConfig(vehicles=["skyline_2000gtr"], duration_s=DURATION_S,
                                 drive="launch_brake_slalom", record_dir=str(path)))
    return once(tmp_path_factory, "launch_brake_slalom_4s", build)
