"""Test isolation for ROS graph tests: every pytest-xdist worker gets its own
ROS_DOMAIN_ID, and discovery stays on this host (same-domain parallel tests
would cross-talk)."""

import os

_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_index = int("".join(ch for ch in _worker if ch.isdigit()) or 0)
os.environ["ROS_DOMAIN_ID"] = str(40 + _index)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
