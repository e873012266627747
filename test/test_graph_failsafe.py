"""Failsafe (SPEC §3): with one process per node, the powertrain process is
killed while the car drives.  Within the answer timeout the world puts the
car in failsafe -- no drive, full brake -- logs one error naming the
powertrain, and keeps simulating at real time; the car brakes to a stop.
When a new powertrain process starts, lockstep resumes, and the car drives
off again when the programme next asks for a gear."""

import signal
import subprocess
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.experimental import EventsExecutor

from car_sim.launch import GraphConfig, process_commands
from car_sim_msgs.msg import WheelStates

TIMEOUT_S = 0.5
RATE_HZ = 500.0

DRIVE = """
name: failsafe_test
steps:
  - {t_s: 0.2, gear_request: 1}
  - {t_s: 0.5, throttle: 0.5}
  - {t_s: 16.0, gear_request: 1}
  - {t_s: 17.0, gear_request: 1}
  - {t_s: 600.0}
"""


class Probe:
    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("failsafe_probe", context=self.ctx)
        self.ticks = []     # (wall, tick, speed)
        self.diag = []
        self.node.create_subscription(WheelStates, "/wheel_states", self._ws, 100)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 100)
        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def _ws(self, m):
        self.ticks.append((time.monotonic(), m.tick, m.speed_m_s))

    def spin_until(self, cond, timeout, what):
        t0 = time.monotonic()
        while not cond():
            self.ex.spin_once(timeout_sec=0.02)
            assert time.monotonic() - t0 < timeout, f"timed out waiting for {what}"

    def spin_for(self, seconds):
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            self.ex.spin_once(timeout_sec=0.02)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def car_status(diag_array):
    return next(s for s in diag_array.status if "car" in s.name)


def test_a_killed_powertrain_puts_the_car_in_failsafe_and_a_new_one_resumes(tmp_path):
    drive = tmp_path / "failsafe.yaml"
    drive.write_text(DRIVE)
    cfg = GraphConfig(vehicles=["skyline_2000gtr"], duration_s=0.0, drive=str(drive),
                      answer_timeout_s=TIMEOUT_S, rate_hz=RATE_HZ)
    cmds = dict(process_commands(cfg))
    world_log = open(tmp_path / "world.log", "w+")
    procs = {}

    def start(name):
        out = world_log if name == "world" else subprocess.DEVNULL
        procs[name] = subprocess.Popen(cmds[name], stdout=out, stderr=subprocess.STDOUT,
                                       start_new_session=True)

    probe = Probe()
    try:
        for name in cmds:
            start(name)
        # driving: over 3 m/s
        probe.spin_until(lambda: probe.ticks and probe.ticks[-1][2] > 3.0, 90.0, "the launch")
        assert "failsafe" not in (tmp_path / "world.log").read_text()
        procs["/powertrain"].kill()
        procs["/powertrain"].wait()
        killed_at = time.monotonic()

        # failsafe within the timeout (plus a margin for a loaded machine)
        probe.spin_until(lambda: any(car_status(d).level == DiagnosticStatus.ERROR for d in probe.diag),
                         10.0, "an ERROR diagnostic")
        error = next(car_status(d) for d in probe.diag if car_status(d).level == DiagnosticStatus.ERROR)
        assert "powertrain" in error.message
        assert "input_mapper" not in error.message and "drivetrain" not in error.message
        log = (tmp_path / "world.log").read_text()
        assert log.count("no answer from powertrain") == 1, log
        first_error_wall = probe.ticks[-1][0]
        assert first_error_wall - killed_at < TIMEOUT_S + 5.0

        # the world goes on at real time and the car, braked, stops
        tick0 = probe.ticks[-1][1]
        probe.spin_for(3.0)
        advanced = probe.ticks[-1][1] - tick0
        assert 0.5 * 3.0 * RATE_HZ < advanced < 1.2 * 3.0 * RATE_HZ, advanced
        probe.spin_until(lambda: abs(probe.ticks[-1][2]) < 0.05, 30.0, "the failsafe stop")
        assert (tmp_path / "world.log").read_text().count("no answer from powertrain") == 1

        # a new powertrain process: lockstep resumes
        start("/powertrain")
        probe.spin_until(lambda: "answers are back" in (tmp_path / "world.log").read_text(),
                         60.0, "lockstep to resume")
        probe.spin_until(lambda: probe.diag and car_status(probe.diag[-1]).level == DiagnosticStatus.OK,
                         30.0, "an OK diagnostic")
        # the programme asks for first gear again at 16 s: the car drives off
        probe.spin_until(lambda: probe.ticks[-1][1] / RATE_HZ > 18.0, 120.0, "18 s of sim time")
        probe.spin_until(lambda: probe.ticks[-1][2] > 2.0, 60.0, "driving again")
        log = (tmp_path / "world.log").read_text()
        assert log.count("no answer from powertrain") == 1, log
        assert "Traceback" not in log
    finally:
        probe.close()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        world_log.close()
