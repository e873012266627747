"""Drive programmes: timed driver inputs for reproducible runs
(``config/drives/*.yaml``, ``car-sim run --drive``).

A programme is a list of steps, each from time ``t_s`` on setting the inputs
it names; the others keep their values.  ``gear_request`` and ``shift`` are
one-shot: they apply on the first tick at or after ``t_s`` only.  Pure
Python; the input mapper plays a programme tick by tick, so a run is the
same whatever the CPU load.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .model.gearbox import GEAR_NONE
from .model.schema import build, param, require


@dataclass(frozen=True, kw_only=True)
class DriveStep:
    t_s: float = param("s", ge=0.0)
    throttle: Optional[float] = param("1", ge=0.0, le=1.0, default=None)
    brake: Optional[float] = param("1", ge=0.0, le=1.0, default=None)
    clutch: Optional[float] = param("1", ge=0.0, le=1.0, default=None)
    handbrake: Optional[float] = param("1", ge=0.0, le=1.0, default=None)
    steer: Optional[float] = param("1", ge=-1.0, le=1.0, default=None)
    gear_request: Optional[int] = param("1", ge=-1, le=20, default=None)
    shift: Optional[int] = param("1", ge=-1, le=1, default=None)


@dataclass(frozen=True, kw_only=True)
class DriveProgramme:
    name: str = param()
    steps: tuple[DriveStep, ...] = param()
    description: Optional[str] = param(default=None)

    def __post_init__(self):
        require(len(self.steps) >= 1, "steps", [], "at least one step")
        for i in range(1, len(self.steps)):
            require(self.steps[i].t_s >= self.steps[i - 1].t_s, f"steps[{i}].t_s",
                    self.steps[i].t_s, "times in increasing order")

    @property
    def duration_s(self) -> float:
        return self.steps[-1].t_s


CONTINUOUS = ("throttle", "brake", "clutch", "handbrake", "steer")


class ProgrammePlayer:
    """Driver inputs of a programme at each tick (ticks in order)."""

    def __init__(self, programme: DriveProgramme, dt: float):
        self.programme = programme
        self.dt = dt
        self.values = {k: 0.0 for k in CONTINUOUS}
        self._next = 0

    def at(self, tick: int) -> dict:
        """Inputs for ``tick`` (call with increasing ticks): a dict with the
        five pedals/steer and ``gear_request``/``shift`` for this tick."""
        t = tick * self.dt
        gear, shift = GEAR_NONE, 0
        steps = self.programme.steps
        while self._next < len(steps) and steps[self._next].t_s <= t + 1e-9:
            step = steps[self._next]
            for k in CONTINUOUS:
                v = getattr(step, k)
                if v is not None:
                    self.values[k] = v
            if step.gear_request is not None:
                gear = step.gear_request
            if step.shift is not None:
                shift = step.shift
            self._next += 1
        return {**self.values, "gear_request": gear, "shift": shift}

    def fill(self, inputs, tick: int) -> None:
        """Set ``inputs`` (a :class:`car_sim.model.vehicle_set.DriverInputs`,
        every car alike) to the programme's values for ``tick``."""
        p = self.at(tick)
        for k in CONTINUOUS:
            getattr(inputs, k)[:] = p[k]
        inputs.gear_request[:] = p["gear_request"]
        inputs.shift[:] = p["shift"]


def load_drive(name_or_path: str) -> DriveProgramme:
    from .config import load_yaml, resolve_preset

    path = resolve_preset("drives", name_or_path)
    return build(DriveProgramme, load_yaml(path), source=str(path))
