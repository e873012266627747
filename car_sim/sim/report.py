"""Human-readable rendering of scenario results (SI inside, km/h and g at
the edge only)."""

from __future__ import annotations

G = 9.80665


def _fmt(key: str, value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        extra = ""
        if key.endswith("_m_s") and "accel" not in key:
            extra = f"  ({value * 3.6:.1f} km/h)"
        elif key.endswith("_m_s2"):
            extra = f"  ({value / G:.3f} g)"
        return f"{value:.4g}{extra}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(key, x) if not isinstance(x, str) else x for x in value) + "]"
    return str(value)


def format_result(result: dict) -> str:
    lines = [f"{result['scenario']}: {result['vehicle']}"]
    for key, value in result.items():
        if key in ("scenario", "vehicle"):
            continue
        if isinstance(value, dict):
            lines.append(f"  {key}:")
            for k, val in value.items():
                lines.append(f"    {k:<28} {_fmt(k, val)}")
        else:
            lines.append(f"  {key:<30} {_fmt(key, value)}")
    return "\n".join(lines)
