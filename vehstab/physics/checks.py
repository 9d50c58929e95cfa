"""What a valid model input is, said once for the config and for the constructors.

The config layer (``vehstab.config``) reads YAML and positions its errors in the file; the
core's constructors (``Vehicle``, the motions, ``Hydrodynamics``, ``Fin``, ``Derivative``,
the tolerances) are what a Python caller builds directly.  Both refuse the same inputs with
the same words: this module holds the ranges, the messages (``what is wrong (got X);
expected Y``) and the checks, and the config calls them.  A constructor raises
``ModelError`` whose message begins with the field, as the config spells it
(``inertia[0]: must be > 0 (got -1); expected a positive moment of inertia in kg m^2``);
the config turns the same parts into a positioned ``ConfigError``.

Every numeric field may be an array (a batch): the checks are vectorised, and a refusal
names the first offending point (``at index (3,)``).  What depends on a combination of
fields at a point and is a physical answer rather than an input error (a kinetic energy
that is not positive definite, an equilibrium that does not exist) is not refused here: a
sweep crosses such points, and the result reports them per point.

Only numpy; the lowest layer but one (``errors``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from vehstab.errors import ModelError

# --- ranges ------------------------------------------------------------------------------
MASS_TOLERANCE = 0.02                      # |m - m_displaced| / m_displaced: neutral buoyancy
SEMIAXIS_RANGE = (1e-6, 1e6)
DENSITY_RANGE = (1e-3, 1e5)
GRAVITY_RANGE = (1e-6, 1e3)
TRIANGLE_RTOL = 1e-9                       # I_i + I_j >= I_k (1 - this)
UNIT_RTOL = 1e-6                           # |gravity_direction| = 1 to this, then normalised
SYMMETRY_RTOL = 1e-9                       # |A_ij - A_ji| <= this * max(|A_ij|, |A_ji|)

# --- the words of a refusal ----------------------------------------------------------------
RANGE_WHY = ("is outside the range where the model is meaningful and floating-point "
             "arithmetic is safe")
NOT_BOOLEAN = "must be a number, not a boolean"
MISSING = "missing value"
NOT_NUMBER = "must be a number"
TOO_LARGE = "is too large to be a float"
NOT_FINITE = "must be finite"
NOT_POSITIVE = "must be > 0"
NEGATIVE = "must be >= 0"
NOT_TRIPLE = "must be a list of exactly 3 numbers"
NOT_STRING = "must be a string"
NOT_NAME = "must be a non-empty string"
LABEL = 'a label (quote it: "...")'
MOTION_LABEL = 'a label (quote it if it looks like a number: "1")'

# What each vehicle field expects (the config's words).
FLUID_DENSITY = "a positive density in kg/m^3"
GRAVITY = "a positive acceleration in m/s^2"
SEMIAXES = "[a1, a2, a3], three positive lengths in m"
SEMIAXIS = "a positive length in m"
MASS = "neutral, or a positive mass in kg"
CG_OFFSET = "a signed length in m"
INERTIA = "uniform, or [I1, I2, I3] in kg m^2"
MOMENT = "a positive moment of inertia in kg m^2"
SPEED = "a signed speed in m/s"
SPIN = "a signed spin rate in rad/s"
# Magnitudes beyond which a speed or spin means nothing for a vehicle in water (a third of the
# speed of light), well before the arithmetic overflows: a motion at 1e200 m/s overflowed
# ||A|| and came out "computation failed" instead of refused.
SPEED_BOUNDS = (-1e8, 1e8)
SPIN_BOUNDS = (-1e8, 1e8)
ANGLE = "an angle in degrees from the horizontal body axis, positive toward +b3"
ANGLE_BOUNDS = (-360.0, 360.0)
# A fin's fields: (name, unit, expected).
FIN_FIELDS = (("area", "m^2", "a planform area in m^2, >= 0 (0: no fin)"),
              ("x", "m", "a signed position along b1 from the CB in m (negative: aft)"),
              ("lift_slope", "1/rad", "a lift-curve slope in 1/rad, >= 0 (about 2 pi for a thin wing)"))
DEFLECTION_EXPECTED = ("a lift slope per radian of the fin's deflection in 1/rad, >= 0 (omit it for an "
                       "all-moving fin: it is then lift_slope)")


def message(what: str, expected: str, got: str | None = None, hint: str = "") -> str:
    """``what (got X); HINTexpected Y``: the one form of every refusal."""
    return f"{what}{f' (got {got})' if got else ''}; {hint}expected {expected}"


@dataclass(frozen=True)
class Problem:
    """A refused input: at field ``path``, ``what`` is wrong (``got``); ``expected`` what
    would be accepted; ``hint`` (e.g. "did you mean 'Y_v'? ") goes before "expected"."""

    path: str
    what: str
    expected: str
    got: str | None = None
    hint: str = ""

    @property
    def message(self) -> str:
        text = message(self.what, self.expected, self.got, self.hint)
        return f"{self.path}: {text}" if self.path else text

    def error(self) -> ModelError:
        return ModelError(self.message, key_path=self.path or None, what=self.what, got=self.got,
                          expected=self.expected)

    def within(self, prefix: str) -> "Problem":
        """The same problem at ``prefix.path`` (a field of a field)."""
        path = prefix + ("" if not self.path else self.path if self.path.startswith("[") else "." + self.path)
        return Problem(path, self.what, self.expected, self.got, self.hint)


ATTITUDE_READERS_HINT = ("a law that reads no attitude (no phi, theta, psi or z gains nor their integrals, no potential "
                         "shaping; feed back p, q, r instead)")


def turning_attitude(reader: str, motion: str) -> tuple[str, str]:
    """What and expected of a refused motion whose attitude turns (Gamma_dot = Gamma x Omega
    != 0) while ``reader`` (``"cg_offset"``: gravity's moment; else a config key of the
    controller, ``Control.attitude_readers``) reads Gamma: no equilibrium there."""
    if reader == "cg_offset":
        return (f"{motion} with cg_offset != 0 is not a relative equilibrium",
                "spin: 0, or axis: b3 (or cg_offset: 0)")
    return (f"{motion} with control.{reader} (which reads the attitude Gamma) is not a relative equilibrium of the "
            "closed loop: Gamma_dot = Gamma x Omega != 0, so Gamma has no steady value",
            f"spin: 0, or axis: b3, or {ATTITUDE_READERS_HINT}")


def fail(path: str, what: str, expected: str, got: str | None = None, hint: str = "") -> ModelError:
    return Problem(path, what, expected, got, hint).error()


def show(value: Any) -> str:
    """Short text of a refused value, for ``(got X)``."""
    if isinstance(value, (str, bytes)):
        text = repr(value)
    elif isinstance(value, (bool, np.bool_)):
        text = "true" if value else "false"
    elif isinstance(value, (int, float, np.integer, np.floating)):
        text = f"{float(value):g}" if isinstance(value, (float, np.floating)) else str(int(value))
    elif isinstance(value, np.ndarray):
        text = f"an array of shape {value.shape}" if value.size > 3 else np.array2string(value, separator=", ")
    elif isinstance(value, (list, tuple)):
        text = f"a {type(value).__name__} of {len(value)} item{'s' if len(value) != 1 else ''}"
    else:
        text = f"a {type(value).__name__}"
    return text if len(text) <= 60 else text[:57] + "..."


def _at(index: tuple[int, ...]) -> str:
    return f" at index {index[0] if len(index) == 1 else index}" if index else ""


def numbers(value: Any, path: str, expected: str, trailing: tuple[int, ...] = ()) -> np.ndarray:
    """``value`` as a float array whose trailing axes are ``trailing`` (a number, or an array
    of them: any leading axes are a batch); refused if it is not made of real numbers.

    Text (``"0.05"``), booleans, None, complex numbers and objects are refused with the
    config's words; the array is a view where it can be (no copy of a float array).
    """
    if value is None:
        raise fail(path, MISSING, expected)
    if isinstance(value, (bool, np.bool_)):
        raise fail(path, NOT_BOOLEAN, expected, show(value))
    if isinstance(value, (str, bytes)):
        raise fail(path, NOT_NUMBER, expected, show(value))
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        raise fail(path, NOT_NUMBER, expected, show(value)) from None
    if arr.dtype.kind == "b":
        raise fail(path, NOT_BOOLEAN, expected, show(value))
    if arr.dtype.kind == "O" and arr.size and all(isinstance(x, int) and not isinstance(x, bool) for x in arr.flat):
        raise fail(path, TOO_LARGE, expected, show(value))
    if arr.dtype.kind not in "iuf":
        raise fail(path, NOT_NUMBER, expected, show(value))
    if trailing and (arr.ndim < len(trailing) or arr.shape[arr.ndim - len(trailing):] != trailing):
        what = NOT_TRIPLE if trailing == (3,) else f"must be a {'x'.join(map(str, trailing))} matrix"
        raise fail(path, what, expected, f"shape {arr.shape}")
    with np.errstate(all="ignore"):
        return arr.astype(float, copy=False)


def check_values(x: np.ndarray, path: str, expected: str, *, positive: bool = False, nonnegative: bool = False,
                 bounds: tuple[float, float] | None = None, unit: str = "") -> None:
    """Every value of ``x`` finite, and > 0, >= 0 or within ``bounds`` as asked (the order in
    which the config checks a number); refused at the first point that is not."""
    tests: list[tuple[np.ndarray, str, str]] = [(~np.isfinite(x), NOT_FINITE, expected)]
    if positive:
        tests.append((x <= 0, NOT_POSITIVE, expected))
    if nonnegative:
        tests.append((x < 0, NEGATIVE, expected))
    if bounds:
        tests.append(((x < bounds[0]) | (x > bounds[1]), RANGE_WHY, f"{expected} between {bounds[0]:g} and "
                      f"{bounds[1]:g} {unit}"))
    bad_any = np.zeros(x.shape, bool)
    for bad, _, _ in tests:
        bad_any |= bad
    if not bad_any.any():
        return
    index = np.unravel_index(int(np.argmax(bad_any)), x.shape) if x.ndim else ()
    for bad, what, wanted in tests:
        if bad[index]:
            raise fail(path, what, wanted, f"{float(x[index]):g}{_at(tuple(int(i) for i in index))}")


def number(value: Any, path: str, expected: str, **limits: Any) -> np.ndarray:
    """A numeric field (a number or a batch of them): ``numbers`` then ``check_values``."""
    x = numbers(value, path, expected)
    check_values(x, path, expected, **limits)
    return x


def vector(value: Any, path: str, expected: str, item: str | None = None, **limits: Any) -> np.ndarray:
    """A 3-vector field, shape (..., 3); each component is checked as the config checks
    ``path[k]`` (against ``item``, or ``expected``)."""
    x = numbers(value, path, expected, (3,))
    for k in range(3):
        check_values(x[..., k], f"{path}[{k}]", item or expected, **limits)
    return x


def choice(value: Any, path: str, words: tuple[str, ...], codes: tuple[Any, ...], extra: str = "",
           what: str = "unknown value") -> Any:
    """A word of ``words`` (or its code) -> its code; an array of codes is kept as an int array."""
    if isinstance(value, str):
        if value in words:
            return codes[words.index(value)]
        raise fail(path, what, f"one of {', '.join(words)}{extra}", show(value))
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        arr = np.asarray(None)
    ok = arr.dtype.kind in "iuf" and not isinstance(value, (bool, np.bool_)) and np.all(np.isin(arr, codes))
    if not ok:
        raise fail(path, what, f"one of {', '.join(words)}{extra}", show(value))
    return value if arr.ndim == 0 and isinstance(value, (int, np.integer)) else arr.astype(int)


def label(value: Any, path: str, expected: str = LABEL, optional: bool = True, nonempty: bool = False) -> None:
    """A name: a string (non-empty where ``nonempty``), or None where ``optional``."""
    if value is None and optional:
        return
    if not isinstance(value, str):
        raise fail(path, NOT_NAME if nonempty else NOT_STRING, expected, show(value))
    if nonempty and not value.strip():
        raise fail(path, NOT_NAME, expected, show(value))


def instance(value: Any, path: str, kinds: type | tuple[type, ...], expected: str) -> None:
    if not isinstance(value, kinds):
        raise fail(path, f"must be {expected}", expected, show(value))


# --- relations between fields -----------------------------------------------------------------

def triangle_problem(inertia: Any) -> Problem | None:
    """Principal moments of a physical body: I_i + I_j >= I_k (at the first point where not)."""
    x = np.asarray(inertia, dtype=float)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (0, 2, 1)):
        bad = x[..., i] + x[..., j] < x[..., k] * (1 - TRIANGLE_RTOL)
        if np.any(bad):
            index = tuple(int(n) for n in np.argwhere(bad)[0]) if bad.ndim else ()
            p = x[index]
            return Problem("inertia", f"violates the triangle inequality I{i + 1} + I{j + 1} >= I{k + 1}",
                           "principal moments of a physical body (each at most the sum of the other two)",
                           f"I{i + 1} + I{j + 1} = {p[i] + p[j]:g} < I{k + 1} = {p[k]:g}{_at(index)}")
    return None


def displaced_mass(semiaxes: Any, fluid_density: Any) -> np.ndarray:
    """rho (4/3) pi a1 a2 a3, in kg (in the order the config computes it)."""
    a = np.asarray(semiaxes, dtype=float)
    return np.asarray(fluid_density, dtype=float) * (4.0 / 3.0) * math.pi * a[..., 0] * a[..., 1] * a[..., 2]


def neutral_buoyancy_problem(mass: Any, displaced: Any) -> Problem | None:
    """The model assumes neutral buoyancy: mass within ``MASS_TOLERANCE`` of the displaced mass."""
    m, d = np.broadcast_arrays(np.asarray(mass, dtype=float), np.asarray(displaced, dtype=float))
    with np.errstate(all="ignore"):
        rel = (m - d) / d
    bad = ~(np.abs(rel) <= MASS_TOLERANCE)
    if not np.any(bad):
        return None
    index = tuple(int(n) for n in np.argwhere(bad)[0]) if bad.ndim else ()
    mi, di, ri = float(m[index]), float(d[index]), float(rel[index])
    lo, hi = di * (1 - MASS_TOLERANCE), di * (1 + MASS_TOLERANCE)
    where = f" (at index {index[0] if len(index) == 1 else index})" if index else ""
    return Problem("mass", f"{mi:g} kg is {abs(ri) * 100:.1f} % from the displaced mass {di:.4g} kg{where}; the "
                   f"model assumes neutral buoyancy (within {MASS_TOLERANCE * 100:g} %)",
                   f"mass: neutral, or between {lo:.4g} and {hi:.4g} kg")


def symmetric_problem(matrix: np.ndarray, path: str, names: Iterable[str] | None = None,
                      expected: str = "a symmetric matrix") -> Problem | None:
    """A (..., n, n) matrix equal to its transpose to ``SYMMETRY_RTOL`` (the first pair that is not)."""
    t = np.swapaxes(matrix, -1, -2)
    bad = np.abs(matrix - t) > SYMMETRY_RTOL * np.maximum(np.abs(matrix), np.abs(t))
    if not np.any(bad):
        return None
    where = tuple(int(n) for n in np.argwhere(bad)[0])
    *index, i, j = where
    i, j = min(i, j), max(i, j)
    label_of = (lambda r, c: f"[{r}, {c}]") if names is None else (lambda r, c: list(names)[6 * r + c])
    a, b = float(matrix[(*index, i, j)]), float(matrix[(*index, j, i)])
    return Problem(path, f"must be symmetric, but {label_of(i, j)} = {a:g} and {label_of(j, i)} = {b:g}"
                   f"{_at(tuple(index))}", expected)


def check_tolerances(tolerances: Any) -> None:
    """Every field of a tolerance dataclass a finite number in (0, 1): a relative tolerance
    (``Tolerances(growth_rtol=-1)`` would call every stable motion unstable)."""
    import dataclasses

    for f in dataclasses.fields(tolerances):
        value = getattr(tolerances, f.name)
        if not dataclasses.is_dataclass(value):
            expected = f"a relative tolerance, a number in (0, 1) (default {f.default:g})"
            x = number(value, f.name, expected)
            if x.ndim or not 0 < float(x) < 1:
                raise fail(f.name, "must be a single number in (0, 1)", expected, show(value))
