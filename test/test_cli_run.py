"""``car-sim run`` options that are refused before anything starts, and
the network environment the launcher gives the graph."""

import subprocess
import sys

import pytest

from car_sim.launch import network_environment
from car_sim.model.schema import ConfigError


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "car_sim.cli", *args], capture_output=True,
                          text=True, timeout=60)


def test_discovery_stays_on_this_host_unless_network_is_asked_for():
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert network_environment(env=env) == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    env = {}
    network_environment(domain_id=42, network=True, env=env)
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_DOMAIN_ID": "42"}


@pytest.mark.parametrize("domain", [-1, 102, 214, 233])
def test_domain_ids_outside_the_valid_ranges_are_refused(domain):
    with pytest.raises(ConfigError, match="0-101 or 215-232"):
        network_environment(domain_id=domain, env={})


@pytest.mark.parametrize("args, needle", [
    (["--duration", "-3"], "--duration"),
    (["--rate-hz", "5"], "--rate-hz"),
    (["--drive", "no_such_programme"], "no_such_programme"),
    (["--domain-id", "150"], "--domain-id"),
    (["--vehicle", "no_such_car", "--duration", "1"], "no_such_car"),
])
def test_bad_run_options_are_one_line_and_exit_2(args, needle):
    out = run_cli("run", *args)
    assert out.returncode == 2, out
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_an_existing_bag_is_not_overwritten(tmp_path):
    out = run_cli("run", "--duration", "1", "--record", str(tmp_path))
    assert out.returncode == 2 and "--overwrite" in out.stderr, out


def test_keyboard_teleop_needs_a_terminal():
    out = subprocess.run([sys.executable, "-m", "car_sim.cli", "run", "--teleop", "keyboard"],
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "terminal" in out.stderr, out
