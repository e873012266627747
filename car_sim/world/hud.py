"""Drawing into an RGB frame (numpy only): lines, discs, a 5x7 bitmap
font, and the heads-up display of a rendered frame -- tachometer (arc,
ticks and needle), speed in km/h, gear (R, N, 1..n) and a SHIFT lamp.

Everything works on ``(H, W, 3)`` uint8 arrays in pixel coordinates
(x right, y down).  Lines are drawn by stamping a disc along the segment
every half pixel, so the cost grows with the length of what is drawn, not
with the size of the image; nothing here is antialiased (a frame of video
hides it, and pure colours keep the debug arrows recognisable by colour).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# 5x7 glyphs, one string of 5 cells per row ('#' = ink).  Lower case is
# drawn as upper case; an unknown character as a blank.
_GLYPHS = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    "A": (".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "B": ("####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."),
    "C": (".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."),
    "D": ("###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."),
    "E": ("#####", "#....", "#....", "####.", "#....", "#....", "#####"),
    "F": ("#####", "#....", "#....", "####.", "#....", "#....", "#...."),
    "G": (".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"),
    "H": ("#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "I": (".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "J": ("..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."),
    "K": ("#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"),
    "L": ("#....", "#....", "#....", "#....", "#....", "#....", "#####"),
    "M": ("#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"),
    "N": ("#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"),
    "O": (".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "P": ("####.", "#...#", "#...#", "####.", "#....", "#....", "#...."),
    "Q": (".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"),
    "R": ("####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"),
    "S": (".####", "#....", "#....", ".###.", "....#", "....#", "####."),
    "T": ("#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."),
    "U": ("#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "V": ("#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."),
    "W": ("#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."),
    "X": ("#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"),
    "Y": ("#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."),
    "Z": ("#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"),
    "/": ("....#", "....#", "...#.", "..#..", ".#...", "#....", "#...."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    ":": (".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    "%": ("##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"),
    ">": (".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#..."),
    " ": (".....",) * 7,
}
GLYPH_W, GLYPH_H = 5, 7
_GLYPH_BITS = {ch: np.array([[c == "#" for c in row] for row in rows], dtype=bool)
               for ch, rows in _GLYPHS.items()}


def text_size(text: str, scale: int = 1) -> tuple[int, int]:
    """(width, height) in pixels of ``text`` at ``scale`` (one blank column
    between characters)."""
    n = len(text)
    return (max(0, n * (GLYPH_W + 1) - 1) * scale, GLYPH_H * scale)


def text_mask(text: str, scale: int = 1) -> np.ndarray:
    """Boolean ink mask (h, w) of ``text``."""
    w, h = text_size(text, scale)
    mask = np.zeros((GLYPH_H, max(w // scale, 0)), dtype=bool)
    for k, ch in enumerate(text.upper()):
        bits = _GLYPH_BITS.get(ch, _GLYPH_BITS[" "])
        mask[:, k * (GLYPH_W + 1):k * (GLYPH_W + 1) + GLYPH_W] = bits
    return np.repeat(np.repeat(mask, scale, axis=0), scale, axis=1)


def _blend(img, ys, xs, color, alpha):
    c = np.asarray(color, dtype=float)
    if alpha >= 1.0:
        img[ys, xs] = c.astype(np.uint8)
    else:
        px = img[ys, xs].astype(float)
        img[ys, xs] = (px + (c - px) * alpha).astype(np.uint8)


def draw_mask(img, x: int, y: int, mask: np.ndarray, color, alpha: float = 1.0):
    """Ink ``mask`` into ``img`` with its top-left corner at (x, y), clipped."""
    H, W = img.shape[:2]
    h, w = mask.shape
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, W), min(y + h, H)
    if x0 >= x1 or y0 >= y1:
        return
    sub = mask[y0 - y:y1 - y, x0 - x:x1 - x]
    ys, xs = np.nonzero(sub)
    _blend(img, ys + y0, xs + x0, color, alpha)


def draw_text(img, x: int, y: int, text: str, color, scale: int = 1, alpha: float = 1.0,
              anchor: str = "left"):
    """Text with its top at ``y``; ``anchor`` left, center or right of ``x``."""
    w, _ = text_size(text, scale)
    if anchor == "center":
        x -= w // 2
    elif anchor == "right":
        x -= w
    draw_mask(img, int(x), int(y), text_mask(text, scale), color, alpha)


def fill_rect(img, x0, y0, x1, y1, color, alpha: float = 1.0):
    H, W = img.shape[:2]
    x0, y0, x1, y1 = (int(round(v)) for v in (x0, y0, x1, y1))
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if x0 >= x1 or y0 >= y1:
        return
    region = img[y0:y1, x0:x1]
    c = np.asarray(color, dtype=float)
    if alpha >= 1.0:
        region[:] = c.astype(np.uint8)
    else:
        region[:] = (region + (c - region) * alpha).astype(np.uint8)


def _disc_offsets(radius_px: float) -> np.ndarray:
    r = max(radius_px, 0.5)
    k = int(math.ceil(r))
    dy, dx = np.mgrid[-k:k + 1, -k:k + 1]
    keep = dx * dx + dy * dy <= r * r + 0.25
    return np.stack([dy[keep], dx[keep]], axis=1)


def line_pixels(p0, p1, width_px: float, shape) -> tuple[np.ndarray, np.ndarray]:
    """Pixel rows and columns (unique, clipped to ``shape``) covered by a
    segment ``width_px`` wide from ``p0`` to ``p1`` (x, y)."""
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    n = int(math.ceil(2.0 * float(np.hypot(*(p1 - p0))))) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.rint(p0 + (p1 - p0) * t).astype(np.int64)           # (n, 2) x, y
    off = _disc_offsets(width_px / 2.0)
    ys = (pts[:, 1][:, None] + off[None, :, 0]).ravel()
    xs = (pts[:, 0][:, None] + off[None, :, 1]).ravel()
    H, W = shape[:2]
    ok = (ys >= 0) & (ys < H) & (xs >= 0) & (xs < W)
    flat = np.unique(ys[ok] * W + xs[ok])
    return flat // W, flat % W


def draw_line(img, p0, p1, color, width_px: float = 2.0, alpha: float = 1.0):
    ys, xs = line_pixels(p0, p1, width_px, img.shape)
    if len(ys):
        _blend(img, ys, xs, color, alpha)


def draw_arrow(img, p0, p1, color, width_px: float = 3.0, head_px: float = 10.0):
    """A shaft and a two-stroke head at ``p1`` (pixel coordinates)."""
    draw_line(img, p0, p1, color, width_px)
    d = np.asarray(p1, float) - np.asarray(p0, float)
    n = float(np.hypot(*d))
    if n < 1.0:
        return
    d /= n
    head = min(head_px, 0.6 * n)
    for s in (1.0, -1.0):
        c, sn = math.cos(math.radians(150.0)), s * math.sin(math.radians(150.0))
        back = np.array([d[0] * c - d[1] * sn, d[0] * sn + d[1] * c])
        draw_line(img, p1, np.asarray(p1, float) + back * head, color, width_px)


def draw_disc(img, center, radius_px: float, color, alpha: float = 1.0):
    H, W = img.shape[:2]
    off = _disc_offsets(radius_px)
    ys = int(round(center[1])) + off[:, 0]
    xs = int(round(center[0])) + off[:, 1]
    ok = (ys >= 0) & (ys < H) & (xs >= 0) & (xs < W)
    if ok.any():
        _blend(img, ys[ok], xs[ok], color, alpha)


# -- heads-up display --------------------------------------------------------

PANEL = (18, 20, 24)
INK = (235, 235, 235)
DIM = (90, 92, 98)
NEEDLE = (255, 150, 20)
RED_ZONE = (200, 45, 35)
SHIFT_LIT = (255, 190, 30)
ARC_START_DEG = 225.0     # needle angle at 0 rpm (screen angles, counter-clockwise from +x)
ARC_SWEEP_DEG = 270.0     # clockwise sweep to full scale


@dataclass(frozen=True)
class HudState:
    """What the HUD shows: engine speed, forward speed, gear, shifting."""

    rpm: float
    speed_m_s: float
    gear: int                 # -1 reverse, 0 neutral, 1..n
    shifting: bool = False
    target_gear: int = 0


def gear_label(gear: int) -> str:
    return "R" if gear < 0 else "N" if gear == 0 else str(int(gear))


class Hud:
    """The HUD of one frame size: a panel in the bottom-right corner with a
    tachometer (0 to at least 600 rpm past the rev limit, in whole
    thousands, red from the limit), the gear, a SHIFT lamp and the speed in km/h.  The static parts
    (panel, arc, ticks, numbers) are drawn once; :meth:`draw` blends them
    into a frame and adds the needle and the figures."""

    def __init__(self, width: int, height: int, rev_limit_rpm: float, idle_rpm: float = 0.0):
        self.scale = max(0.85 * height / 480.0, 0.5)
        s = self.scale
        self.full_scale_rpm = 1000.0 * math.ceil((rev_limit_rpm + 600.0) / 1000.0)
        self.rev_limit_rpm = rev_limit_rpm
        pw, ph = int(round(250 * s)), int(round(165 * s))
        margin = int(round(10 * s))
        self.rect = (width - pw - margin, height - ph - margin, width - margin, height - margin)
        self.radius = 70.0 * s
        self.center = (82.0 * s, 84.0 * s)             # in the panel
        self._column_x = int(round(205 * s))           # centre of the gear/speed column
        self._static = self._draw_static(pw, ph)

    # the panel's fixed layer, as an RGB image and a coverage mask
    def _draw_static(self, pw, ph):
        s = self.scale
        layer = np.zeros((ph, pw, 3), dtype=np.uint8)
        layer[:] = PANEL
        cx, cy = self.center
        r = self.radius
        yy, xx = np.mgrid[0:ph, 0:pw]
        dist = np.hypot(xx - cx, yy - cy)
        ang = np.degrees(np.arctan2(-(yy - cy), xx - cx))      # screen y is down
        # angle along the sweep (0 at 0 rpm .. ARC_SWEEP at full scale)
        along = (ARC_START_DEG - ang) % 360.0
        band = (dist <= r) & (dist >= r - 4.0 * s) & (along <= ARC_SWEEP_DEG)
        layer[band] = INK
        red_from = ARC_SWEEP_DEG * self.rev_limit_rpm / self.full_scale_rpm
        red = (dist <= r) & (dist >= r - 9.0 * s) & (along >= red_from) & \
            (along <= ARC_SWEEP_DEG)
        layer[red] = RED_ZONE
        font = max(1, int(round(1.4 * s)))
        for k in range(int(self.full_scale_rpm // 1000) + 1):
            a = math.radians(ARC_START_DEG - ARC_SWEEP_DEG * k * 1000.0 / self.full_scale_rpm)
            u = np.array([math.cos(a), -math.sin(a)])
            c = np.array([cx, cy])
            draw_line(layer, c + u * (r - 12.0 * s), c + u * (r - 2.0 * s), INK, 2.0 * s)
            tx, ty = c + u * (r - 22.0 * s)
            draw_text(layer, int(tx), int(ty - 3.5 * font), str(k), INK, font, anchor="center")
            half = a - math.radians(ARC_SWEEP_DEG * 500.0 / self.full_scale_rpm)
            if k < self.full_scale_rpm // 1000:
                u2 = np.array([math.cos(half), -math.sin(half)])
                draw_line(layer, c + u2 * (r - 7.0 * s), c + u2 * (r - 2.0 * s), INK, 1.0)
        draw_text(layer, int(cx), int(cy + 0.62 * r), "X1000 RPM", DIM,
                  max(1, int(round(s))), anchor="center")
        draw_text(layer, self._column_x, int(round(128 * s)), "KM/H", DIM,
                  max(1, int(round(1.5 * s))), anchor="center")
        return layer

    def needle_angle_rad(self, rpm: float) -> float:
        frac = min(max(rpm / self.full_scale_rpm, 0.0), 1.0)
        return math.radians(ARC_START_DEG - ARC_SWEEP_DEG * frac)

    def draw(self, img: np.ndarray, state: HudState, alpha: float = 0.85):
        """Blend the panel into ``img`` and draw the live figures."""
        x0, y0, x1, y1 = self.rect
        region = img[y0:y1, x0:x1]
        region[:] = (region + (self._static.astype(float) - region) * alpha).astype(np.uint8)
        s = self.scale
        cx, cy = x0 + self.center[0], y0 + self.center[1]
        a = self.needle_angle_rad(state.rpm if math.isfinite(state.rpm) else 0.0)
        reach = self.radius - 6.0 * s
        tip = (cx + math.cos(a) * reach, cy - math.sin(a) * reach)
        tail = (cx - math.cos(a) * 10.0 * s, cy + math.sin(a) * 10.0 * s)
        draw_line(img, tail, tip, NEEDLE, max(2.0, 3.0 * s))
        draw_disc(img, (cx, cy), 6.0 * s, NEEDLE)
        rpm_text = f"{state.rpm:.0f}" if math.isfinite(state.rpm) else "----"
        draw_text(img, int(cx), int(cy + 0.30 * self.radius), rpm_text, INK,
                  max(1, int(round(2 * s))), anchor="center")
        col = x0 + self._column_x
        shown = state.target_gear if state.shifting else state.gear
        draw_text(img, col, int(y0 + 10 * s), gear_label(shown),
                  SHIFT_LIT if state.shifting else INK, max(1, int(round(6 * s))),
                  anchor="center")
        draw_text(img, col, int(y0 + 62 * s), "SHIFT", SHIFT_LIT if state.shifting else DIM,
                  max(1, int(round(1.5 * s))), anchor="center")
        kmh = abs(state.speed_m_s) * 3.6 if math.isfinite(state.speed_m_s) else float("nan")
        draw_text(img, col, int(y0 + 88 * s), f"{kmh:.0f}" if math.isfinite(kmh) else "---",
                  INK, max(1, int(round(4 * s))), anchor="center")
