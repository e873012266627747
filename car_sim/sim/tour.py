"""The proving-ground programme (offline): launch through the gears, a hard
stop, a slalom and every surface, as one table."""

from __future__ import annotations

import time

from ..config import load_vehicle
from .scenarios import Options, accel, brake, slalom, surfaces

KMH = 3.6


def run_tour(vehicle: str = "skyline_2000gtr", rate_hz: float = 500.0) -> dict:
    v = load_vehicle(vehicle)
    opts = Options(rate_hz=rate_hz)
    t0 = time.perf_counter()
    out = {"vehicle": v.name, "rate_hz": rate_hz}
    out["launch"] = accel(v, opts)
    out["hard_brake_100"] = brake(v, Options(rate_hz=rate_hz, speed_kmh=100.0))
    out["slalom_60"] = slalom(v, Options(rate_hz=rate_hz, speed_kmh=60.0))
    out["surfaces"] = surfaces(v, opts)
    out["wall_s"] = time.perf_counter() - t0
    return out


def format_tour(r: dict) -> str:
    def f(x, fmt="{:.2f}"):
        return "n/a" if x is None else fmt.format(x)

    la, hb, sl = r["launch"], r["hard_brake_100"], r["slalom_60"]
    lines = [f"Proving-ground programme: {r['vehicle']} (offline, {r['rate_hz']:g} Hz)",
             "",
             f"  launch      0-100 km/h {f(la['time_0_100_s'])} s, 0-400 m "
             f"{f(la['time_0_400m_s'])} s, up-shifts at "
             + ", ".join(f"{t:.2f}" for t in la["shift_times_s"]) + " s",
             f"  hard brake  100-0 km/h in {f(hb['stopping_distance_m'], '{:.1f}')} m, "
             f"{f(hb['stopping_time_s'])} s",
             f"  slalom      {sl['gates']} gates at 60 km/h in {f(sl['time_through_s'])} s, "
             f"peak {f(sl['max_lateral_accel_m_s2'] / 9.80665, '{:.2f}')} g, "
             f"path error <= {f(sl['max_path_error_m'])} m",
             "",
             "  surface        0-50 km/h [s]   50-0 km/h [m]"]
    for name, s in r["surfaces"].items():
        lines.append(f"  {name:<14} {f(s['time_0_50_s']):>12}   "
                     f"{f(s['stopping_distance_50_m'], '{:.1f}'):>12}")
    lines.append("")
    lines.append(f"  ({r['wall_s']:.0f} s wall)")
    return "\n".join(lines)
