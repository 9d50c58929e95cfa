"""Hydrodynamic forces beyond the ideal fluid: SNAME derivatives and fin lift.

The ideal-fluid (added-mass) forces, the Munk moment among them, come from the
Lie-Poisson equations themselves; this module adds the rest as a body-frame force and
moment F(nu) = (X, Y, Z, K, M, N), a polynomial in the velocities
nu = (u, v, w, p, q, r) = (v1, v2, v3, Omega1, Omega2, Omega3) in SNAME order
(docs/physics.md, "Hydrodynamic forces, fins and thrust").

* A derivative is named by a force letter, an underscore and a product of velocity
  symbols, each optionally in |..|: ``Y_v`` multiplies v, ``Y_uv`` multiplies u v,
  ``X_u|u|`` multiplies u |u|.  Its sign is the physical one (damping: ``Y_v < 0``).
* A fin (or pair of fins) at x along b1, planform area S and lift slope c_La feels the
  local cross-flow and opposes it at either sign of the speed:
  vertical plane: Y = -1/2 rho S c_La |u| (v + x r), N = x Y;
  horizontal plane: Z = -1/2 rho S c_La |u| (w - x q), M = -x Z.

Everything is batched over leading axes; every numeric field of ``Derivative`` and
``Fin`` may be an array that broadcasts with the vehicle's batch shape.  SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vehstab.errors import non_ascii_note
from vehstab.physics import checks

Array = NDArray[np.float64]
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")
VELOCITY_NAMES = ("u", "v", "w", "p", "q", "r")
# SNAME orders forces (X, Y, Z, K, M, N) and velocities (u, v, w, p, q, r) = (v, Omega);
# the body frame's state orders them (Pi, P) = (K, M, N, X, Y, Z) and (Omega, v).  This
# permutation takes SNAME rows or columns to body order, and is its own inverse.
SNAME_TO_BODY = np.array([3, 4, 5, 0, 1, 2])
FIN_PLANES = ("vertical", "horizontal")


def parse_term(name: str) -> tuple[int, tuple[tuple[int, bool], ...]]:
    """Split a derivative name into its force index and its velocity factors.

    Parameters
    ----------
    name
        e.g. ``"Y_v"``, ``"N_uv"``, ``"X_u|u|"``.

    Returns
    -------
    (force, factors)
        ``force`` indexes ``FORCE_NAMES``; each factor is ``(velocity index, absolute)``.

    Raises
    ------
    ValueError
        With a message saying what is wrong and what is accepted.
    """
    expected = ("a force letter X, Y, Z, K, M or N, '_', then a product of velocity symbols "
                "u, v, w, p, q, r, each optionally in |..| (e.g. Y_v, N_uv, X_u|u|)")
    if not isinstance(name, str) or "_" not in name:
        raise ValueError(f"not a derivative name; expected {expected}")
    return _parse_term(name, expected)


@lru_cache(maxsize=1024)        # hydro_force parses every name at every call
def _parse_term(name: str, expected: str) -> tuple[int, tuple[tuple[int, bool], ...]]:
    letter, _, body = name.partition("_")
    if letter not in FORCE_NAMES:
        raise ValueError(f"unknown force letter {letter!r}; expected {expected}")
    if body.endswith("dot"):
        raise ValueError("an acceleration derivative is added mass, not a hydrodynamic force; "
                         "give it under 'added_mass'")
    factors: list[tuple[int, bool]] = []
    i = 0
    while i < len(body):
        absolute = body[i] == "|"
        symbol = body[i + 1:i + 2] if absolute else body[i]
        if absolute and body[i + 2:i + 3] != "|":
            raise ValueError(f"unclosed |..| at {body[i:]!r}; expected {expected}")
        if symbol not in VELOCITY_NAMES:
            raise ValueError(f"unknown velocity symbol {symbol!r}; expected {expected}")
        factors.append((VELOCITY_NAMES.index(symbol), absolute))
        i += 3 if absolute else 1
    if not factors:
        raise ValueError(f"no velocity symbol after '_'; expected {expected}")
    return FORCE_NAMES.index(letter), tuple(factors)


def suggest_term(name: str) -> str | None:
    """A valid derivative name close to ``name`` (letter case, a missing '_'), or None."""
    if not isinstance(name, str) or len(name) < 2:
        return None
    candidate = f"{name[0].upper()}_{name[1:].lstrip('_').lower()}"
    try:
        parse_term(candidate)
    except ValueError:
        return None
    return candidate if candidate != name else None


def term_exponents(name: str) -> tuple[int, int]:
    """(alpha, beta) of a derivative's SI unit kg m^alpha s^beta: the force's unit (N = kg m
    s^-2, or N m) over its factors' (m/s for u, v, w; 1/s for p, q, r)."""
    force, factors = parse_term(name)
    return (1 if force < 3 else 2) - sum(1 for k, _ in factors if k < 3), len(factors) - 2


def term_unit(name: str) -> str:
    """The SI unit of a derivative's coefficient, as text: ``kg/s`` for Y_v, ``kg/m`` for
    X_u|u|, ``kg m^2/s`` for N_r, ``kg s/m^2`` for X_uuu."""
    alpha, beta = term_exponents(name)
    power = lambda symbol, k: symbol if k == 1 else f"{symbol}^{k}"          # noqa: E731
    above = ["kg"] + ([power("m", alpha)] if alpha > 0 else []) + ([power("s", beta)] if beta > 0 else [])
    below = ([power("m", -alpha)] if alpha < 0 else []) + ([power("s", -beta)] if beta < 0 else [])
    unit = " ".join(above)
    if below:
        unit += "/" + (below[0] if len(below) == 1 else "(" + " ".join(below) + ")")
    return unit


@dataclass(frozen=True)
class Derivative:
    """One SNAME term: ``value`` times the product of the factors of ``name`` (SI).

    Parameters
    ----------
    name
        e.g. ``"Y_v"``, ``"N_uv"``, ``"X_u|u|"`` (``parse_term``).
    value
        The coefficient in SI, with its physical sign (damping < 0); a number or an array.

    Raises
    ------
    ModelError
        A name that is not a velocity derivative (with a suggestion), or a value that is not
        a finite number, in the config's words.
    """

    name: str
    value: ArrayLike

    def __post_init__(self) -> None:
        check_derivative(self)

    @property
    def force(self) -> int:
        return parse_term(self.name)[0]

    @property
    def factors(self) -> tuple[tuple[int, bool], ...]:
        return parse_term(self.name)[1]


@dataclass(frozen=True)
class Fin:
    """A fin, or a pair of fins, lifting in one plane.

    Parameters
    ----------
    name
        A label.
    plane
        ``"vertical"`` (resists sway and yaw) or ``"horizontal"`` (heave and pitch).
    area
        Total planform area S in that plane, m^2.
    x
        Position along b1 from the CB, m (negative: aft).
    lift_slope
        c_La, 1/rad.
    deflection_slope
        c_Ld, 1/rad: the lift per radian of the fin's own deflection when it is an actuator
        (``physics.control``); None for an all-moving fin, whose c_Ld is c_La.

    Raises
    ------
    ModelError
        A name that is not a string, an unknown plane, or an area, position, lift slope or
        deflection slope that is not a finite number (>= 0 but for x), in the config's words.
    """

    name: str
    plane: str
    area: ArrayLike
    x: ArrayLike
    lift_slope: ArrayLike
    deflection_slope: ArrayLike | None = None

    def __post_init__(self) -> None:
        check_fin(self)


@dataclass(frozen=True)
class Hydrodynamics:
    """The force model beyond the ideal fluid: SNAME derivatives and fins.

    Parameters
    ----------
    derivatives
        ``Derivative`` terms, each name at most once (a list is stored as a tuple).
    fins
        ``Fin`` objects, each name at most once.

    Raises
    ------
    ModelError
        An item that is not a ``Derivative`` or ``Fin``, or a repeated name, naming the item
        (``fins[1].name: duplicate fin name ...``).
    """

    derivatives: tuple[Derivative, ...] = ()
    fins: tuple[Fin, ...] = ()

    def __post_init__(self) -> None:
        check_hydrodynamics(self)

    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of every coefficient (memoised: a simulation asks ~10^5 times)."""
        cached = self.__dict__.get("_batch_shape")
        if cached is None:
            shapes = [np.shape(d.value) for d in self.derivatives]
            shapes += [np.broadcast_shapes(np.shape(f.area), np.shape(f.x), np.shape(f.lift_slope),
                                           np.shape(f.deflection_slope) if f.deflection_slope is not None else ())
                       for f in self.fins]
            cached = np.broadcast_shapes(*shapes) if shapes else ()
            object.__setattr__(self, "_batch_shape", cached)
        return cached


def check_derivative(d: Derivative) -> None:
    """``Derivative``'s Raises, in the config's words (``config.hydro``)."""
    if not isinstance(d.name, str):
        raise checks.fail("name", checks.NOT_STRING, "a derivative name such as Y_v", checks.show(d.name))
    if d.name.endswith("dot"):
        raise checks.fail("name", "an acceleration derivative is added mass, not a hydrodynamic force: give it as "
                          "the vehicle's added_mass matrix", "a velocity derivative such as Y_v, N_r or X_u|u|",
                          repr(d.name))
    try:
        parse_term(d.name)
    except ValueError as exc:
        what, _, expected = str(exc).partition("; expected ")
        close = suggest_term(d.name)
        raise checks.fail("name", what, expected or "a derivative name such as Y_v", repr(d.name),
                          non_ascii_note(d.name) + (f"did you mean {close!r}? " if close else "")) from None
    checks.number(d.value, "value", f"a coefficient of {d.name} in {term_unit(d.name)} (signs as published: damping < 0)")


def check_fin(fin: Fin) -> None:
    """``Fin``'s Raises, in the config's words (``config.hydro``)."""
    checks.label(fin.name, "name", optional=False)
    if fin.plane not in FIN_PLANES:
        raise checks.fail("plane", "unknown value", f"one of {', '.join(FIN_PLANES)}", checks.show(fin.plane))
    for key, _, expected in checks.FIN_FIELDS:
        checks.number(getattr(fin, key), key, expected, nonnegative=key != "x")
    if fin.deflection_slope is not None:
        checks.number(fin.deflection_slope, "deflection_slope", checks.DEFLECTION_EXPECTED, nonnegative=True)


def check_hydrodynamics(hydro: Hydrodynamics) -> None:
    """``Hydrodynamics``'s Raises; lists become tuples (the dataclass is frozen and hashed)."""
    for key, kind in (("derivatives", Derivative), ("fins", Fin)):
        items = getattr(hydro, key)
        if isinstance(items, kind):
            items = (items,)
        if not isinstance(items, (tuple, list)):
            raise checks.fail(key, f"must be a list of {kind.__name__} objects",
                              f"e.g. {key}=[{kind.__name__}(...), ...]", checks.show(items))
        seen: dict[str, int] = {}
        for i, item in enumerate(items):
            if not isinstance(item, kind):
                raise checks.fail(f"{key}[{i}]", f"must be a {kind.__name__}", f"{kind.__name__}(...) objects",
                                  checks.show(item))
            if item.name in seen:
                what = "fin" if kind is Fin else "derivative"
                raise checks.fail(f"{key}[{i}].name", f"duplicate {what} name",
                                  f"a name not already used by {key}[{seen[item.name]}]", repr(item.name))
            seen[item.name] = i
        object.__setattr__(hydro, key, tuple(items))


def _common_shape(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """np.broadcast_shapes, without its ~3 us when the shapes agree or are scalar."""
    wide = [s for s in shapes if s]
    if all(s == wide[0] for s in wide[1:]):
        return wide[0] if wide else ()
    return np.broadcast_shapes(*shapes)


def fin_gain(fin: Fin, rho: ArrayLike, deflection: bool = False) -> Array:
    """k = 1/2 rho S c: with c the lift slope c_La, or, for the lift of the fin's own
    deflection (``deflection``), its ``deflection_slope`` where given."""
    slope = fin.deflection_slope if deflection and fin.deflection_slope is not None else fin.lift_slope
    return 0.5 * np.asarray(rho, dtype=float) * np.asarray(fin.area, dtype=float) * np.asarray(slope, dtype=float)


def _fin_rows(fin: Fin, rho: ArrayLike) -> tuple[int, int, Array, Array, Array]:
    """The fin's (force row, moment row, gain k = 1/2 rho S c_La, arm x, sign s) with
    cross-flow c = (lateral velocity) + s x (rotation): vertical (Y, N, v + x r, N = x Y),
    horizontal (Z, M, w - x q, M = -x Z)."""
    k = fin_gain(fin, rho)
    x = np.asarray(fin.x, dtype=float)
    if fin.plane == "vertical":
        return 1, 5, k, x, np.ones_like(x)
    if fin.plane == "horizontal":
        return 2, 4, k, x, -np.ones_like(x)
    raise ValueError(f"unknown fin plane {fin.plane!r}; expected one of {FIN_PLANES}")


_FIN_COLUMNS = {1: (1, 5), 2: (2, 4)}            # force row -> (lateral velocity, rotation) in nu


def components(x: Array) -> list:
    """The components of x along its last axis: numpy scalars for a single vector, whose
    arithmetic costs ~0.06 us an operation against ~0.5 us for a 0-d array's (a
    simulation's right-hand side is a few hundred such operations, ~10^5 times), else
    views (...).  The same IEEE operations either way, so the same bits."""
    return list(x) if x.ndim == 1 else [x[..., k] for k in range(x.shape[-1])]


def stacked(parts: list, shape: tuple[int, ...]) -> Array:
    """``components``' inverse: ``parts`` (each broadcasting to ``shape``) along a new last
    axis, (shape, len(parts))."""
    out = np.empty(shape + (len(parts),))
    for k, part in enumerate(parts):
        out[..., k] = part
    return out


class ForceModel(NamedTuple):
    """``hydro_force``'s terms at one fluid density, laid out once (``force_model``): a
    simulation evaluates F ~10^5 times on a single state, where each term's set-up (its
    name parsed, the fin's gain 1/2 rho S c_La) would cost more than its arithmetic.

    ``shape`` is the coefficients' broadcast shape; each derivative is (force row,
    factors, coefficient) as ``parse_term`` gives them; each fin is (force row, moment
    row, lateral and rotation columns of nu, -k, s x): lift = -k |u| (nu_lat + s x nu_rot),
    and the moment s x lift (``_fin_rows``).
    """

    shape: tuple[int, ...]
    derivatives: tuple[tuple[int, tuple[tuple[int, bool], ...], Array], ...]
    fins: tuple[tuple[int, int, int, int, Array, Array], ...]

    def __call__(self, nu: Array) -> Array:
        """F(nu), (..., 6): ``hydro_force``, each row summed from 0 in the terms' order."""
        nu = np.asarray(nu, dtype=float)
        velocity = components(nu)
        rows = [0.0] * 6
        for force, factors, term in self.derivatives:
            for k, absolute in factors:
                term = term * (abs(velocity[k]) if absolute else velocity[k])
            rows[force] = rows[force] + term
        speed = abs(velocity[0])
        for row, moment, lateral, rotation, minus_gain, arm in self.fins:
            lift = minus_gain * speed * (velocity[lateral] + arm * velocity[rotation])
            rows[row] = rows[row] + lift
            rows[moment] = rows[moment] + arm * lift
        return stacked(rows, _common_shape(nu.shape[:-1], self.shape))


def force_model(hydro: Hydrodynamics, rho: ArrayLike) -> ForceModel:
    """The ``ForceModel`` of ``hydro`` in a fluid of density ``rho`` (kg/m^3)."""
    derivatives = tuple(parse_term(d.name) + (np.asarray(d.value, dtype=float)[()],) for d in hydro.derivatives)
    fins = []
    for fin in hydro.fins:
        row, moment, gain, x, s = _fin_rows(fin, rho)
        fins.append((row, moment, *_FIN_COLUMNS[row], (-gain)[()], (s * x)[()]))
    return ForceModel(_common_shape(hydro.batch_shape(), np.shape(rho)), derivatives, tuple(fins))


def hydro_force(hydro: Hydrodynamics, rho: ArrayLike, nu: Array) -> Array:
    """F(nu) = (X, Y, Z, K, M, N) in N and N m, shape (..., 6), for nu = (u, v, w, p, q, r).

    The sum of every derivative's term and every fin's lift (module docstring), in that
    order (``ForceModel``; ``dynamics.Forcing`` keeps one for its many calls).
    """
    return force_model(hydro, rho)(nu)


def hydro_force_jacobian(hydro: Hydrodynamics, rho: ArrayLike, nu: Array, zero_sign: float = 0.0) -> Array:
    """dF/dnu, shape (..., 6, 6): rows (X, Y, Z, K, M, N), columns (u, v, w, p, q, r).

    Product rule on each monomial, with d|x|/dx = sign(x), and ``zero_sign`` at x = 0.
    The default 0 is the derivative wherever F is differentiable at x = 0: u|u| is C^1
    there, and so is a fin's -k |u| c (c its cross-flow, v + x r or w - x q) where c = 0.
    Where F is not differentiable (``kinks``: a fin with cross-flow at u = 0, whose one-sided
    derivatives dF/du are -+k c, or |v| alone times a nonzero factor at v = 0), ``zero_sign``
    +1 or -1 gives the one-sided Jacobians, for x -> 0+ and x -> 0-.
    """
    nu = np.asarray(nu, dtype=float)
    shape = _common_shape(nu.shape[:-1], hydro.batch_shape(), np.shape(rho))
    out = np.zeros(shape + (6, 6))
    for d in hydro.derivatives:
        force, factors = parse_term(d.name)
        c = np.asarray(d.value, dtype=float)
        values = [np.abs(nu[..., k]) if absolute else nu[..., k] for k, absolute in factors]
        for j, (k, absolute) in enumerate(factors):
            partial = c * (_sign(nu[..., k], zero_sign) if absolute else 1.0)
            for i, value in enumerate(values):
                if i != j:
                    partial = partial * value
            out[..., force, k] += partial
    for fin in hydro.fins:
        row, moment, gain, x, s = _fin_rows(fin, rho)
        lateral, rotation = _FIN_COLUMNS[row]
        speed = np.abs(nu[..., 0])
        grad = np.zeros(shape + (6,))
        grad[..., 0] = -gain * _sign(nu[..., 0], zero_sign) * (nu[..., lateral] + s * x * nu[..., rotation])
        grad[..., lateral] = -gain * speed
        grad[..., rotation] = -gain * speed * s * x
        out[..., row, :] += grad
        out[..., moment, :] += (s * x)[..., None] * grad
    return out


def _sign(x: Array, zero_sign: float) -> Array:
    """sign(x), with ``zero_sign`` where x = 0."""
    return np.where(x == 0, zero_sign, np.sign(x)) if zero_sign else np.sign(x)


def kinks(hydro: Hydrodynamics, rho: ArrayLike, nu: Array) -> tuple[NDArray[np.bool_], list[tuple[str, int, Array]]]:
    """Where F is not differentiable at nu (..., 6): (mask (...), the terms that kink, each
    as (description, the velocity k whose |nu_k| kinks, mask)).

    A monomial c |x_k| R (x_k in it once) at x_k = 0 has the one-sided derivatives +-c R in
    x_k: a kink wherever c R != 0.  A fin's lift -k |u| c_f, with cross-flow c_f = v + x r
    (vertical) or w - x q (horizontal), kinks at u = 0 wherever c_f != 0: its one-sided
    dF/du are -+k c_f (docs/physics.md, "Hydrodynamic forces, fins and thrust").  x_k |x_k|
    and |x_k|^2 are C^1 at 0.  ``nu`` is taken as it is: a component the caller knows to be
    zero must be exactly 0.
    """
    nu = np.asarray(nu, dtype=float)
    shape = _common_shape(nu.shape[:-1], hydro.batch_shape(), np.shape(rho))
    out = np.zeros(shape, bool)
    terms: list[tuple[str, int, Array]] = []
    for d in hydro.derivatives:
        _, factors = parse_term(d.name)
        c = np.asarray(d.value, dtype=float)
        for k, absolute in factors:
            if not absolute or sum(1 for j, _ in factors if j == k) != 1:
                continue
            rest = c * np.ones(shape)
            for j, a in factors:
                if j != k:
                    rest = rest * (np.abs(nu[..., j]) if a else nu[..., j])
            here = (nu[..., k] == 0) & (rest != 0)
            if np.any(here):
                terms.append((f"{d.name} at {VELOCITY_NAMES[k]} = 0", k, here))
                out |= here
    for fin in hydro.fins:
        row, _, gain, x, s = _fin_rows(fin, rho)
        lateral, rotation = _FIN_COLUMNS[row]
        cross_flow = nu[..., lateral] + s * x * nu[..., rotation]
        here = np.broadcast_to((nu[..., 0] == 0) & (gain != 0) & (cross_flow != 0), shape)
        if np.any(here):
            flow = f"{VELOCITY_NAMES[lateral]} {'+' if fin.plane == 'vertical' else '-'} x {VELOCITY_NAMES[rotation]}"
            terms.append((f"the {fin.name} fin's lift -k |u| ({flow}) at u = 0 with cross-flow", 0, here))
            out |= here
    return out, terms


def _map_coefficients(hydro: Hydrodynamics, fn) -> Hydrodynamics:
    """The model with ``fn`` applied to every numeric field (derivative values, fin area,
    x and lift slope)."""
    return Hydrodynamics(
        derivatives=tuple(Derivative(d.name, fn(d.value)) for d in hydro.derivatives),
        fins=tuple(Fin(f.name, f.plane, fn(f.area), fn(f.x), fn(f.lift_slope),
                       None if f.deflection_slope is None else fn(f.deflection_slope)) for f in hydro.fins))


def broadcast_hydro(hydro: Hydrodynamics, shape: tuple[int, ...]) -> Hydrodynamics:
    """Every coefficient broadcast to batch ``shape`` and flattened to one batch axis, so
    that it lines up with a flattened batch of states (a scalar model stays scalar)."""
    if hydro.batch_shape() == ():
        return hydro
    return _map_coefficients(hydro, lambda x: np.broadcast_to(np.asarray(x, dtype=float), shape).reshape(-1))


def take_hydro(hydro: Hydrodynamics, index: NDArray[np.intp]) -> Hydrodynamics:
    """The sub-batch ``index`` of a flattened model (``broadcast_hydro``); scalar: itself."""
    if hydro.batch_shape() == ():
        return hydro
    return _map_coefficients(hydro, lambda x: np.asarray(x)[index])
