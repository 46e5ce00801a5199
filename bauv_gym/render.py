"""rgb_array rendering: a picture of the vehicle, drawn straight into a uint8 array (numpy only, no matplotlib).

Dive: side view, forward to the right and depth down. The body is pitched by theta (nose up for theta > 0), the two fins
(the far one lighter, a few pixels behind) at theta + beta about their root, the reference depth is a dashed line, the
depth of the last seconds trails behind the vehicle at the forward speed, grid lines every metre.
Yaw: top view, north (X) up and east (Y) right; the body points along psi (clockwise from north), the fins stand out
from both sides at psi + beta, the reference heading is a dashed arrow, the compass ring has ticks every 30 deg.
Top left: time, output, reference and applied bias angle in a 3x5 bitmap font. A frame takes about a millisecond.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

WIDTH, HEIGHT = 400, 300
PIXELS_PER_METRE = 37.5  # dive: 8 m of depth on the 300 rows
TRAIL_SECONDS = 7.0  # dive: how much of the history trails behind the vehicle

_WATER_TOP, _WATER_BOTTOM = np.array([40, 110, 160]), np.array([10, 40, 80])
_GRID, _GRID_ZERO = (30, 80, 120), (90, 150, 190)
_BODY, _BODY_EDGE, _NOSE = (235, 200, 60), (120, 90, 20), (200, 60, 40)
_FIN, _FIN_FAR = (240, 120, 40), (170, 110, 70)
_REFERENCE, _TRAIL, _TEXT = (255, 255, 255), (150, 220, 150), (255, 255, 255)

# pixel centres, shared by every frame (a drawing slices them to its bounding box)
_YY, _XX = (a.astype(np.float32) + 0.5 for a in np.mgrid[0:HEIGHT, 0:WIDTH])

_GLYPHS_3X5 = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", "-": "000000111000000", ".": "000000000000010",
    " ": "000000000000000", "+": "000010111010000", "t": "010111010010011", "s": "011100010001110",
    "m": "000110111101101", "z": "000111011110111", "e": "111100111100111", "g": "111100101101111",
    "d": "001001111101111", "p": "111101111100100", "i": "010000010010010", "f": "011100110100100",
    "n": "000110101101101",
}
_CHARS = "".join(_GLYPHS_3X5)
_CELLS = np.zeros((len(_CHARS), 5, 4), dtype=bool)  # one 5x4 cell a character: its 3x5 dots and a blank column
_CELLS[:, :, :3] = np.array([[b == "1" for b in bits] for bits in _GLYPHS_3X5.values()]).reshape(-1, 5, 3)
_ATLAS = {scale: _CELLS.repeat(scale, axis=1).repeat(scale, axis=2) for scale in (1, 2)}  # the two sizes used
_BACKGROUNDS: dict[str, np.ndarray] = {}


def draw_frame(
    plane: str,
    state: np.ndarray,
    reference: float,
    bias_angle: float,
    time: float,
    history: Sequence[tuple[float, float, float, float]] = (),
    speed: float = 0.8,
) -> np.ndarray:
    """The (HEIGHT, WIDTH, 3) uint8 picture of one vehicle.

    plane: "dive" (state (w, q, z, theta)) or "yaw" (state (v, r, psi, X, Y)); reference: the output's reference (m or
    rad); bias_angle: the applied fin bias angle (rad); history: the env's (t, y, r, beta) rows, drawn as the dive trail;
    speed: the forward speed (m/s) that spaces the trail.
    """
    image = _background(plane).copy()
    if plane == "dive":
        z, theta = float(state[2]), float(state[3])
        _draw_dive(image, z, theta, float(reference), float(bias_angle), float(time), history, float(speed))
        lines = (f"t {time:.2f} s", f"z {z:+.2f} m", f"set {reference:+.2f} m")
    else:
        psi = float(state[2])
        _draw_yaw(image, psi, float(reference), float(bias_angle))
        lines = (f"t {time:.2f} s", f"psi {math.degrees(psi):+.1f} deg", f"set {math.degrees(reference):+.1f} deg")
    for row, text in enumerate((*lines, f"fin {math.degrees(bias_angle):+.1f} deg")):
        _text(image, text, 6, 6 + 14 * row, _TEXT)
    return image


# ----- the two views ---------------------------------------------------------------
def _draw_dive(image, z, theta, reference, beta, time, history, speed) -> None:
    # the view follows the vehicle in whole metres once it leaves the +-3.5 m around the origin
    centre = 0.0 if max(abs(z), abs(reference)) < 3.5 else float(round(z))
    row_of = lambda depth: HEIGHT / 2 + (depth - centre) * PIXELS_PER_METRE  # noqa: E731
    for metre in range(int(centre) - 5, int(centre) + 6):
        r = int(row_of(metre))
        if 0 <= r < HEIGHT:
            image[r, :] = _GRID_ZERO if metre == 0 else _GRID
            _text(image, f"{metre:d}", WIDTH - 24, r + 2, _GRID_ZERO, scale=1)
    r = int(row_of(reference))
    if 0 <= r < HEIGHT:  # dashed: 12 px on, 8 off
        dashes = (np.arange(WIDTH) % 20) < 12
        image[max(r - 1, 0) : r + 1, dashes] = _REFERENCE
    cx, cy = WIDTH * 0.55, row_of(z)
    if history:  # where the vehicle was: t seconds ago it was speed * t behind
        rows = np.asarray(history[-int(TRAIL_SECONDS * 200) :], dtype=float)
        cols = (cx - (time - rows[:, 0]) * speed * PIXELS_PER_METRE).astype(int)
        trail_rows = row_of(rows[:, 1]).astype(int)
        keep = (cols >= 0) & (cols < WIDTH - 1) & (trail_rows >= 0) & (trail_rows < HEIGHT - 1)
        cols, trail_rows = cols[keep], trail_rows[keep]
        for dr in (0, 1):
            image[trail_rows + dr, cols] = _TRAIL
    # screen rows grow downwards, so nose-up pitch turns the body axis to -row
    axis = np.array([math.cos(theta), -math.sin(theta)])
    far = np.array([-4.0, -4.0])  # the far fin, seen past the body
    _vehicle(image, cx, cy, axis, _rotate(axis, -beta), ((far, False, _FIN_FAR), (np.zeros(2), False, _FIN)))


def _draw_yaw(image, psi, reference, beta) -> None:
    cx, cy = WIDTH / 2, HEIGHT / 2 + 10
    radius = 120.0
    axis = np.array([math.sin(psi), -math.cos(psi)])  # north up, clockwise positive
    starboard = np.array([-axis[1], axis[0]])
    _vehicle(image, cx, cy, axis, _rotate(axis, beta), ((-24.0 * starboard, True, _FIN), (24.0 * starboard, True, _FIN)))
    # the set-point arrow from just past the nose (when on course) to the ring
    ref_dir = np.array([math.sin(reference), -math.cos(reference)])
    _dashed(image, cx, cy, ref_dir, 72.0, radius - 12, _REFERENCE)
    tip = np.array([cx, cy]) + ref_dir * radius
    normal = np.array([-ref_dir[1], ref_dir[0]])
    _fill_convex(image, np.array([tip, tip - 14 * ref_dir + 7 * normal, tip - 14 * ref_dir - 7 * normal]), _REFERENCE)


def _vehicle(image, cx, cy, axis, fin_axis, fins) -> None:
    """Body (an ellipse along `axis`), nose dot, tail fin, and the fins with their chord along `fin_axis`.

    fins: (offset of the fin's root from the body's root point in pixels, strut from the hull or not, colour) per fin,
    drawn in order (the dive view draws the far fin first, shifted up and aft; the yaw view one fin on each side).
    """
    centre = np.array([cx, cy])
    normal = np.array([-axis[1], axis[0]])
    tail = centre - 62 * axis
    _fill_convex(image, np.array([tail + 6 * axis, tail - 16 * axis + 16 * normal, tail - 16 * axis - 16 * normal]), _BODY_EDGE)
    _ellipse(image, cx, cy, axis, 66.0, 17.0, _BODY_EDGE)
    _ellipse(image, cx, cy, axis, 63.0, 14.0, _BODY)
    _ellipse(image, *(centre + 50 * axis), axis, 7.0, 5.0, _NOSE)
    root = centre + 12 * axis  # the fins sit forward of the centre of gravity
    fin_normal = np.array([-fin_axis[1], fin_axis[0]])
    for offset, strut, colour in fins:
        pivot = root + offset
        if strut:
            _line(image, *root, *pivot, 3.0, _BODY_EDGE)
        # chord 34 px about a pivot at its quarter chord, tapering from 6 to 4 px
        lead, trail = pivot + 9 * fin_axis, pivot - 25 * fin_axis
        _fill_convex(image, np.array([lead + 3 * fin_normal, lead - 3 * fin_normal, trail - 2 * fin_normal, trail + 2 * fin_normal]), colour)


# ----- primitives --------------------------------------------------------------------
def _background(plane: str) -> np.ndarray:
    if plane not in _BACKGROUNDS:
        shade = np.linspace(0.0, 1.0, HEIGHT)[:, None] if plane == "dive" else np.full((HEIGHT, 1), 0.35)
        column = (_WATER_TOP + (_WATER_BOTTOM - _WATER_TOP) * shade).astype(np.uint8)
        image = np.repeat(column[:, None, :], WIDTH, axis=1)
        if plane != "dive":  # compass ring and 30-degree ticks, fixed
            cx, cy, radius = WIDTH / 2, HEIGHT / 2 + 10, 120.0
            distance = np.hypot(_XX - cx, _YY - cy)
            image[np.abs(distance - radius) < 1.0] = _GRID_ZERO
            for k in range(12):
                direction = np.array([math.sin(k * math.pi / 6), -math.cos(k * math.pi / 6)])
                _line(image, *(np.array([cx, cy]) + direction * (radius - (10 if k % 3 else 18))), *(np.array([cx, cy]) + direction * radius), 2.0, _GRID_ZERO)
            _text(image, "0", int(cx) - 2, int(cy - radius) - 12, _GRID_ZERO, scale=2)
        _BACKGROUNDS[plane] = image
    return _BACKGROUNDS[plane]


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    """`v` turned by `angle` in screen coordinates (rows down: positive turns clockwise on screen)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _box(points: np.ndarray, pad: float = 0.0) -> tuple[int, int, int, int] | None:
    x0, y0 = np.floor(points.min(axis=0) - pad).astype(int)
    x1, y1 = np.ceil(points.max(axis=0) + pad).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, WIDTH), min(y1, HEIGHT)
    return None if x0 >= x1 or y0 >= y1 else (x0, y0, x1, y1)


def _fill_convex(image: np.ndarray, points: np.ndarray, colour) -> None:
    """Fill the convex polygon `points` ((n, 2) of x, y, either winding): pixel centres on the inner side of every edge."""
    box = _box(points)
    if box is None:
        return
    x0, y0, x1, y1 = box
    xs, ys = _XX[y0, x0:x1], _YY[y0:y1, x0][:, None]  # a row and a column: each edge test broadcasts them
    corners = points.tolist()
    area = sum(ax * by - bx * ay for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1]))
    sign = 1.0 if area >= 0 else -1.0
    inside = np.ones((y1 - y0, x1 - x0), dtype=bool)
    for (px, py), (qx, qy) in zip(corners, corners[1:] + corners[:1]):
        ex, ey = sign * (qx - px), sign * (qy - py)
        inside &= ex * (ys - py) >= ey * (xs - px)
    image[y0:y1, x0:x1][inside] = colour


def _ellipse(image: np.ndarray, cx: float, cy: float, axis: np.ndarray, a: float, b: float, colour) -> None:
    box = _box(np.array([[cx, cy]]), pad=a)
    if box is None:
        return
    x0, y0, x1, y1 = box
    dx, dy = _XX[y0:y1, x0:x1] - cx, _YY[y0:y1, x0:x1] - cy
    u, v = dx * axis[0] + dy * axis[1], dy * axis[0] - dx * axis[1]
    image[y0:y1, x0:x1][(u / a) ** 2 + (v / b) ** 2 <= 1.0] = colour


def _line(image: np.ndarray, xa: float, ya: float, xb: float, yb: float, width: float, colour) -> None:
    d = np.array([xb - xa, yb - ya])
    length = float(np.hypot(*d))
    if length == 0.0:
        return
    n = np.array([-d[1], d[0]]) * (width / 2 / length)
    a, b = np.array([xa, ya]), np.array([xb, yb])
    _fill_convex(image, np.array([a + n, b + n, b - n, a - n]), colour)


def _dashed(image: np.ndarray, cx: float, cy: float, direction: np.ndarray, start: float, stop: float, colour) -> None:
    for s in np.arange(start, stop, 14.0):
        a, b = np.array([cx, cy]) + direction * s, np.array([cx, cy]) + direction * min(s + 8.0, stop)
        _line(image, *a, *b, 2.0, colour)


def _text(image: np.ndarray, text: str, x: int, y: int, colour, scale: int = 2) -> None:
    """`text` (the characters of _GLYPHS_3X5; others are blank) with its top left at (x, y), `scale` pixels a dot."""
    atlas = _ATLAS[scale]
    cells = atlas[[_CHARS.find(c) if c in _CHARS else _CHARS.index(" ") for c in text]]
    mask = cells.transpose(1, 0, 2).reshape(atlas.shape[1], -1)
    h, w = min(mask.shape[0], HEIGHT - y), min(mask.shape[1], WIDTH - x)
    if h > 0 and w > 0 and x >= 0 and y >= 0:
        image[y : y + h, x : x + w][mask[:h, :w]] = colour
