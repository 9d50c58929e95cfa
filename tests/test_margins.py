"""Loop-at-a-time margins (vehstab.stability.closed_loop.margins).

(a) Closed forms: K/(s(s+1)(s+2)), a first-order loop, conditionally stable loops (an
    open-loop unstable plant, so a lower gain margin), three gain crossovers, a crossover at
    high frequency, relative degree 2 and 3.
(b) Random stable loops: every reported crossing checked by evaluating L(jw) with a linear
    solve, none missed against a dense log grid (10^5 points, sign changes bracketed and
    refined by brentq), gain margins by the eigenvalues of A0 - k b c, the disk margin
    against the grid's max of |S - 1/2| refined by a scalar optimiser; the direct path
    (2m x 2m problems) against the modal one; a batch against its points one at a time.
(c) Degenerate points: unstable, no loop, NaN input, no crossover, mixed in one batch.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import vehstab.stability.closed_loop.margins as margins
from vehstab.stability.closed_loop.margins import loop_margins


def realisation(num, den):
    """Controllable canonical (A0, b, c) of the strictly proper L = num/den (coefficients
    highest power first), and the closed loop A0 - b c."""
    den = np.asarray(den, float)
    num = np.asarray(num, float) / den[0]
    den = den / den[0]
    m = len(den) - 1
    a0 = np.zeros((m, m))
    a0[:-1, 1:] = np.eye(m - 1)
    a0[-1] = -den[1:][::-1]
    b = np.zeros(m)
    b[-1] = 1.0
    c = np.zeros(m)
    c[:len(num)] = num[::-1]
    return a0 - np.outer(b, c), b, c


def margins_of(*loops, **kw):
    return loop_margins(np.stack([l[0] for l in loops]), np.stack([l[1] for l in loops]),
                        np.stack([l[2] for l in loops]), **kw)


def open_loop(a_cl, b, c, w):
    """L(jw) by linear solves with A0 = A_cl + b c."""
    a0 = a_cl + np.outer(b, c)
    w = np.atleast_1d(np.asarray(w, float))
    mats = 1j * w[:, None, None] * np.eye(len(b)) - a0
    return np.linalg.solve(mats, np.broadcast_to(b, (len(w), len(b)))[..., None].astype(complex))[..., 0] @ c


def finite(x):
    x = np.asarray(x)
    return x[np.isfinite(x)]


# --------------------------------------------------------------------------- (a) closed forms

@pytest.mark.parametrize("k", [1.0, 2.0, 5.0])
def test_third_order_integrator(k):
    """L = K/(s(s+1)(s+2)): the phase crosses -180 at w = sqrt(2), where |L| = K/6, so the
    upper gain margin is 6/K; |L| = 1 where x = w^2 solves x^3 + 5x^2 + 4x = K^2, and the
    phase margin there is 90 - atan(w) - atan(w/2)."""
    r = margins_of(realisation([k], [1, 3, 2, 0]))
    assert r.stable[0] and r.has_loop[0] and r.modal[0]
    assert r.gain_upper[0] == pytest.approx(6.0 / k, rel=1e-12)
    assert r.gain_frequencies[0, 1] == pytest.approx(np.sqrt(2.0), rel=1e-12)
    assert np.isnan(r.gain_lower[0]) and np.isnan(r.gain_frequencies[0, 0])
    x = max(root.real for root in np.roots([1, 5, 4, -k * k]) if abs(root.imag) < 1e-12)
    wc = np.sqrt(x)
    assert finite(r.crossovers[0]) == pytest.approx([wc], rel=1e-12)
    pm = 90.0 - np.degrees(np.arctan(wc) + np.arctan(wc / 2))
    assert r.phase_margin[0] == pytest.approx(pm, rel=1e-11)
    assert r.delay_margin[0] == pytest.approx(np.radians(pm) / wc, rel=1e-11)
    # Balanced disk: alpha = 1/max|S - 1/2| on a fine grid, and the paper's formulas.
    w = np.linspace(0.0, 10.0, 200001)
    el = k / (1j * w * (1j * w + 1) * (1j * w + 2) + 1e-300)
    assert r.disk_alpha[0] == pytest.approx(1 / np.max(np.abs(1 / (1 + el) - 0.5)), rel=1e-6)
    a = r.disk_alpha[0]
    assert r.disk_gain[0] == pytest.approx([(2 - a) / (2 + a), (2 + a) / (2 - a)], rel=1e-14)
    assert r.disk_phase[0] == pytest.approx(np.degrees(2 * np.arctan(a / 2)), rel=1e-14)
    assert r.disk_gain[0, 1] < r.gain_upper[0]            # the disk is the more cautious


def test_disk_guarantees_what_the_paper_says():
    """Seiler, Packard and Gahinet (2020), balanced disk (sigma = 0): every factor
    f = (1 + delta/2)/(1 - delta/2), |delta| < alpha, keeps the loop stable; real delta = +-alpha
    give the gain interval, and f = exp(+-j 2 atan(alpha/2)) (|delta| = alpha) the phase."""
    a_cl, b, c = realisation([2.0], [1, 3, 2, 0])
    r = margins_of((a_cl, b, c))
    alpha = r.disk_alpha[0]
    a0 = a_cl + np.outer(b, c)
    rng = np.random.default_rng(5)
    for delta in alpha * 0.999 * np.sqrt(rng.uniform(size=200)) * np.exp(2j * np.pi * rng.uniform(size=200)):
        f = (1 + delta / 2) / (1 - delta / 2)
        # L f in the loop: the closed loop of the complex gain f is A0 - f b c.
        assert np.linalg.eigvals(a0 - f * np.outer(b, c)).real.max() < 0
    phase = np.exp(1j * np.radians(r.disk_phase[0]))
    assert (phase - 1) / (phase + 1) * 2 == pytest.approx(1j * alpha, rel=1e-12)
    # At |delta| = alpha * 1.001 in the worst direction the loop is lost: alpha is tight.
    worst = np.array([1.001 * alpha * np.exp(1j * th) for th in np.linspace(0, 2 * np.pi, 4001)])
    f = (1 + worst / 2) / (1 - worst / 2)
    growth = [np.linalg.eigvals(a0 - fi * np.outer(b, c)).real.max() for fi in f]
    assert max(growth) > 0


def test_first_order_loop_has_no_gain_margin():
    """L = K/(s + a), K > a: no phase crossing (infinite gain margins), one crossover at
    w = sqrt(K^2 - a^2) with phase margin 180 - atan(w/a); |S - 1/2| peaks at w -> inf,
    so alpha = 2 exactly: gains in [0, inf), phase +-90 deg."""
    k, a = 3.0, 1.0
    r = margins_of(realisation([k], [1, a]))
    assert np.isnan(r.gain_lower[0]) and np.isnan(r.gain_upper[0])
    wc = np.sqrt(k * k - a * a)
    assert finite(r.crossovers[0]) == pytest.approx([wc], rel=1e-13)
    assert r.phase_margin[0] == pytest.approx(180.0 - np.degrees(np.arctan(wc / a)), rel=1e-12)
    assert r.disk_alpha[0] == pytest.approx(2.0, rel=1e-9)
    assert r.disk_gain[0, 0] == pytest.approx(0.0, abs=1e-9) and r.disk_gain[0, 1] == np.inf
    assert r.disk_phase[0] == pytest.approx(90.0, rel=1e-9)


def test_open_loop_unstable_plant_has_a_lower_gain_margin():
    """L = K/(s - 1), K > 1: the closed loop s - 1 + kK is stable for k > 1/K, so the lower
    gain margin is 1/K (at w = 0) and there is no upper one; PM = atan(sqrt(K^2 - 1))."""
    k = 4.0
    r = margins_of(realisation([k], [1, -1]))
    assert r.gain_lower[0] == pytest.approx(1 / k, rel=1e-13) and r.gain_frequencies[0, 0] == 0.0
    assert np.isnan(r.gain_upper[0])
    wc = np.sqrt(k * k - 1)
    assert r.phase_margin[0] == pytest.approx(np.degrees(np.arctan(wc)), rel=1e-12)


def test_conditionally_stable_loop_has_both_gain_margins():
    """L = K p^2 (s + 1)^2 / (s^3 (s + p)^2), p = 30, K = 3: the phase, 2 atan w - 270 - 2 atan(w/p),
    is -180 where w^2 - 29 w + 30 = 0, so the loop is stable only for k between the factors
    1/|L| at w = (29 -+ sqrt(721))/2, |L| = K p^2 (1 + w^2) / (w^3 (w^2 + p^2)); checked also
    by the eigenvalues of A0 - k b c at and beyond the margins."""
    k, p = 3.0, 30.0
    a_cl, b, c = realisation(k * p * p * np.polymul([1, 1], [1, 1]), np.polymul([1, 0, 0, 0], [1, 2 * p, p * p]))
    r = margins_of((a_cl, b, c))
    assert r.stable[0]
    w = (29 + np.array([-1, 1]) * np.sqrt(721)) / 2
    want = w ** 3 * (w * w + p * p) / (k * p * p * (1 + w * w))
    assert [r.gain_lower[0], r.gain_upper[0]] == pytest.approx(want, rel=1e-12)
    assert r.gain_frequencies[0] == pytest.approx(w, rel=1e-12)
    a0 = a_cl + np.outer(b, c)
    growth = lambda f: np.linalg.eigvals(a0 - f * np.outer(b, c)).real.max()
    for f, wf in zip(want, w):
        ev = np.linalg.eigvals(a0 - f * np.outer(b, c))
        j = np.argmin(np.abs(ev.real))
        assert abs(ev[j].real) < 1e-9 * np.abs(ev).max() and abs(abs(ev[j].imag) - wf) < 1e-8 * wf
    lo, hi = want
    assert growth(lo * 0.999) > 0 > growth(lo * 1.001) and growth(hi * 0.999) < 0 < growth(hi * 1.001)


def test_three_gain_crossovers():
    """L = 2 (s^2 + 2 (0.5) wn s + wn^2) / ((s + 1)(s^2 + 2 (0.01) wn s + wn^2)), wn = 10: |L|
    falls through 1 near w = sqrt(3), then the resonance (|L| ~ 2/wn x 0.5/0.01 = 10 at wn)
    lifts it through 1 twice more, on either side of wn."""
    wn = 10.0
    a_cl, b, c = realisation(2 * np.array([1, wn, wn * wn]), np.polymul([1, 1], [1, 0.2, wn * wn]))
    r = margins_of((a_cl, b, c))
    assert r.stable[0]
    wc = finite(r.crossovers[0])
    assert len(wc) == 3 and wc[0] < 2 < 8 < wc[1] < wn < wc[2] < 12
    assert np.abs(np.abs(open_loop(a_cl, b, c, wc)) - 1).max() < 1e-12
    el = open_loop(a_cl, b, c, wc)
    pm = 180 + np.degrees(np.angle(el))
    pm = np.where(pm > 180, pm - 360, pm)
    assert finite(r.phase_margins[0]) == pytest.approx(pm, rel=1e-10)
    assert abs(r.phase_margin[0]) == pytest.approx(np.min(np.abs(pm)), rel=1e-10)
    positive = pm > 0
    assert r.delay_margin[0] == pytest.approx(np.min(np.radians(pm[positive]) / wc[positive]), rel=1e-10)


def test_high_frequency_crossover_and_relative_degree():
    """A crossover at ~1e4 rad/s (L = 1e4/(s + 1)); relative degree 2 and 3 (c b = 0): the
    crossings still come out exact."""
    r = margins_of(realisation([1e4], [1, 1]))
    assert finite(r.crossovers[0]) == pytest.approx([np.sqrt(1e8 - 1)], rel=1e-13)
    for den in ([1, 2, 2], [1, 3, 3, 1]):        # 1/(s^2+2s+2) x K, 1/(s+1)^3 x K
        a_cl, b, c = realisation([3.0], den)
        assert c @ b == 0
        r = margins_of((a_cl, b, c))
        wc = finite(r.crossovers[0])
        assert len(wc) == 1 and abs(abs(open_loop(a_cl, b, c, wc)[0]) - 1) < 1e-13
    # K/(s+1)^3: phase crossing at w = sqrt(3) where |L| = K/8.
    assert r.gain_upper[0] == pytest.approx(8 / 3.0, rel=1e-12)
    assert r.gain_frequencies[0, 1] == pytest.approx(np.sqrt(3), rel=1e-12)


def test_defective_closed_loop_takes_the_direct_path():
    """K/(s(s+1)(s+2)) with K = a^2 (3 - 2a), a = 1 - 1/sqrt(3): the closed loop
    s^3 + 3s^2 + 2s + K = (s + a)^2 (s + 3 - 2a) has a double pole, a Jordan block in the
    companion form, whose eigenvectors are (numerically) parallel: the modal form is not to
    be trusted and the 2m x 2m path gives the closed forms."""
    a = 1 - 1 / np.sqrt(3)
    k = a * a * (3 - 2 * a)
    r = margins_of(realisation([k], [1, 3, 2, 0]))
    assert r.stable[0] and not r.modal[0]
    assert r.gain_upper[0] == pytest.approx(6.0 / k, rel=1e-9)
    assert r.gain_frequencies[0, 1] == pytest.approx(np.sqrt(2.0), rel=1e-9)
    x = max(root.real for root in np.roots([1, 5, 4, -k * k]) if abs(root.imag) < 1e-12)
    wc = np.sqrt(x)
    assert finite(r.crossovers[0]) == pytest.approx([wc], rel=1e-9)
    assert r.phase_margin[0] == pytest.approx(90.0 - np.degrees(np.arctan(wc) + np.arctan(wc / 2)), rel=1e-9)


def open_loop_exact(a_cl, b, c, w, digits=25):
    """L(jw) of the float64 data, by an mpmath solve at ``digits`` digits."""
    import mpmath

    mpmath.mp.dps = digits
    m = len(b)
    mat = mpmath.matrix(m, m)
    for i in range(m):
        for j in range(m):
            mat[i, j] = (1j * mpmath.mpf(w) if i == j else 0) - mpmath.mpf(a_cl[i, j])
    x = mpmath.lu_solve(mat, mpmath.matrix([mpmath.mpf(v) for v in b]))
    t = sum(mpmath.mpf(c[i]) * x[i] for i in range(m))
    return complex(t / (1 - t))


def test_an_ill_conditioned_eigenbasis_is_polished(monkeypatch):
    """Closed loops in coordinates of condition ~3e3 (eps kappa ||A|| / |q| ~ 1e-7: the modal
    form alone is good to ~1e-7): the crossings are polished by Newton on T from refined
    solves, and match the exact L of the float64 data (mpmath) to 1e-9."""
    polished = []
    real = margins.polish_crossings
    monkeypatch.setattr(margins, "polish_crossings", lambda *args: polished.append(1) or real(*args))
    rng = np.random.default_rng(7)
    m, checked = 6, 0
    for trial in range(3):
        lam = random_loop(rng, m)[0]
        u = np.linalg.qr(rng.standard_normal((m, m)))[0]
        v = np.linalg.qr(rng.standard_normal((m, m)))[0]
        s = u @ np.diag(np.logspace(0, -3.5, m)) @ v.T
        a, b, c = s @ lam @ np.linalg.inv(s), rng.standard_normal(m), rng.standard_normal(m)
        r = margins_of((a, b, c))
        for w in finite(r.crossovers[0]):
            assert abs(abs(open_loop_exact(a, b, c, w)) - 1) < 1e-9
            checked += 1
        for j, w in enumerate(r.gain_frequencies[0]):
            if np.isfinite(w) and w > 0:
                el = open_loop_exact(a, b, c, w)
                assert abs(el.imag) < 1e-9 * abs(el)
                assert [r.gain_lower[0], r.gain_upper[0]][j] == pytest.approx(-1 / el.real, rel=1e-9)
                checked += 1
    assert checked >= 5 and len(polished) == 3


def test_a_decoupled_plane_is_dropped_exactly(monkeypatch):
    """A rudder-like loop on 4 states of a 10-state closed loop whose other 6 states are
    decoupled (up to 1e-16 round-off): the margins are the 4-state loop's, and the modes the
    loop cannot see are dropped (the m x m problems are 4 x 4)."""
    rng = np.random.default_rng(3)
    lat, b4, c4 = random_loop(rng, 4)
    lon = random_loop(rng, 6)[0]
    states = np.array([1, 3, 5, 8])
    others = np.setdiff1d(np.arange(10), states)
    a = 1e-16 * np.linalg.norm(lat) * rng.standard_normal((10, 10))
    a[np.ix_(states, states)], a[np.ix_(others, others)] = lat, lon
    b, c = np.zeros(10), np.zeros(10)
    b[states], c[states] = b4, c4
    full, small = margins_of((a, b, c)), margins_of((lat, b4, c4))
    for name in ("gain_lower", "gain_upper", "phase_margin", "delay_margin", "disk_alpha"):
        np.testing.assert_allclose(getattr(full, name), getattr(small, name), rtol=1e-9, err_msg=name)
    np.testing.assert_allclose(finite(full.crossovers[0]), finite(small.crossovers[0]), rtol=1e-10)
    seen = []
    real = margins.modal_margins
    monkeypatch.setattr(margins, "modal_margins", lambda q, t: seen.append(q.shape[1]) or real(q, t))
    margins_of((a, b, c))
    assert seen == [4]


def test_the_polish_solves_only_the_states_that_carry_the_loop(monkeypatch):
    """An ill-conditioned 4-state loop (its crossings are polished) inside a 10-state closed
    loop with exact zeros: 3 states driven by the loop's states that never reach its output,
    3 that drive them but are never reached from its input.  T is the 4-state loop's
    exactly, so the refined solves are 4 x 4, and the margins are the 4-state loop's and
    match the exact L of the float64 data."""
    rng = np.random.default_rng(7)
    lam = random_loop(rng, 4)[0]
    u = np.linalg.qr(rng.standard_normal((4, 4)))[0]
    v = np.linalg.qr(rng.standard_normal((4, 4)))[0]
    s = u @ np.diag(np.logspace(0, -3.5, 4)) @ v.T
    lat, b4, c4 = s @ lam @ np.linalg.inv(s), rng.standard_normal(4), rng.standard_normal(4)
    states, driven, driving = np.array([1, 3, 5, 8]), np.array([0, 2, 4]), np.array([6, 7, 9])
    a = np.zeros((10, 10))
    a[np.ix_(states, states)] = lat
    a[np.ix_(driven, driven)] = random_loop(rng, 3)[0]
    a[np.ix_(driving, driving)] = random_loop(rng, 3)[0]
    a[np.ix_(driven, states)] = rng.standard_normal((3, 4))       # the loop drives them ...
    a[np.ix_(states, driving)] = rng.standard_normal((4, 3))      # ... and they drive the loop
    b, c = np.zeros(10), np.zeros(10)
    b[states], c[states] = b4, c4
    assert [(m.tolist(), k.tolist()) for m, k in margins._coupled_states(a[None], b[None], c[None])] == \
        [([0], states.tolist())]
    sizes = []
    real = margins.polish_crossings
    monkeypatch.setattr(margins, "polish_crossings", lambda a, *rest: sizes.append(a.shape[-1]) or real(a, *rest))
    full = margins_of((a, b, c))
    assert sizes == [4]
    small = margins_of((lat, b4, c4))
    for name in ("gain_lower", "gain_upper", "phase_margin", "delay_margin", "disk_alpha"):
        np.testing.assert_allclose(getattr(full, name), getattr(small, name), rtol=1e-9, err_msg=name)
    for w in finite(full.crossovers[0]):
        assert abs(abs(open_loop_exact(a, b, c, w)) - 1) < 1e-9


# --------------------------------------------------------------------------- (b) random loops

def test_the_states_that_carry_a_loop_are_found_point_by_point_in_a_batch():
    """Points of several zero patterns in one batch (two planes coupled or not, a loop whose
    output is unreachable): each point's carried states are the reachability of its own
    pattern (states reached from b through A and reaching c, by powers of the pattern), and
    points are grouped by them."""
    rng = np.random.default_rng(11)
    m, n = 8, 60
    patterns = [rng.random((m, m)) < p for p in (0.15, 0.3, 0.5)]
    patterns.append(np.zeros((m, m), bool))                       # no path: every state
    a = np.stack([rng.standard_normal((m, m)) * patterns[i % 4] for i in range(n)])
    b = rng.standard_normal((n, m)) * (rng.random((n, m)) < 0.3)
    c = rng.standard_normal((n, m)) * (rng.random((n, m)) < 0.3)
    b[:, 0] = c[:, 0] = 1.0
    b[3::4, :] = 0.0
    b[3::4, 7] = 1.0
    c[3::4, 7] = 0.0                                              # b's state never reaches c
    expected = []
    for k in range(n):
        reach = np.linalg.matrix_power(np.eye(m, dtype=int) + (a[k] != 0), m) > 0      # i reached from j
        carried = (reach @ (b[k] != 0) > 0) & ((c[k] != 0) @ reach > 0)
        expected.append(carried if carried.any() else np.ones(m, bool))
    groups = margins._coupled_states(a, b, c)
    assert sorted(i for members, _ in groups for i in members.tolist()) == list(range(n))
    for members, states in groups:
        for k in members.tolist():
            assert np.flatnonzero(expected[k]).tolist() == states.tolist()
    assert len(groups) == len({tuple(np.flatnonzero(e)) for e in expected})


def random_loop(rng, m):
    """A stable closed loop with a fast lightly damped pair (~7 rad/s), slower pairs and real
    modes (0.01 - 5 1/s), in random coordinates; random b and c."""
    blocks = []
    wn, zeta = 7.0 * np.exp(rng.uniform(-0.1, 0.1)), rng.uniform(0.02, 0.3)
    pairs = [(wn, zeta)] + [(np.exp(rng.uniform(np.log(0.05), np.log(3))), rng.uniform(0.05, 0.9))
                             for _ in range(rng.integers(0, (m - 2) // 2 + 1))]
    for wn, zeta in pairs:
        s, w = -zeta * wn, wn * np.sqrt(1 - zeta * zeta)
        blocks.append(np.array([[s, w], [-w, s]]))
    while sum(len(x) for x in blocks) < m:
        blocks.append(np.array([[-np.exp(rng.uniform(np.log(0.01), np.log(5)))]]))
    lam = np.zeros((m, m))
    i = 0
    for blk in blocks:
        lam[i:i + len(blk), i:i + len(blk)] = blk
        i += len(blk)
    s = np.eye(m) + 0.5 * rng.standard_normal((m, m))
    return s @ lam @ np.linalg.inv(s), rng.standard_normal(m), rng.standard_normal(m) * np.exp(rng.uniform(-1, 1))


def grid_reference(a_cl, b, c, n=100_000):
    """Crossings of |L| = 1 and of Im L = 0 (w > 0) by sign changes on a log grid (L through
    the eigen-decomposition of A0, another one than the code's), refined by brentq on L
    from linear solves; and max |S - 1/2| refined by a bounded scalar optimiser."""
    a0 = a_cl + np.outer(b, c)
    lam, vec = np.linalg.eig(a0)
    res = (c @ vec) * np.linalg.solve(vec, b)
    mags = np.abs(np.concatenate([lam, np.linalg.eigvals(a_cl)]))
    w = np.logspace(np.log10(mags[mags > 0].min() * 1e-3), np.log10(mags.max() * 1e3), n)
    el = (res / (1j * w[:, None] - lam)).sum(axis=1)
    one = lambda x: open_loop(a_cl, b, c, x)[0]
    out = {}
    for name, f, g in (("gain", np.abs(el) - 1, lambda x: abs(one(x)) - 1), ("phase", el.imag, lambda x: one(x).imag)):
        roots = []
        for i in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0):
            if g(w[i]) * g(w[i + 1]) < 0:
                roots.append(brentq(g, w[i], w[i + 1], xtol=1e-15 * w[i], rtol=4 * np.finfo(float).eps))
        out[name] = np.array(roots)
    s = np.abs(1 / (1 + el) - 0.5)
    i = int(np.argmax(s))
    opt = minimize_scalar(lambda x: -abs(1 / (1 + one(x)) - 0.5), bounds=(w[max(i - 1, 0)], w[min(i + 1, n - 1)]),
                          method="bounded", options={"xatol": 1e-13 * w[i]})
    out["disk_peak"] = max(-opt.fun, s.max(), abs(1 / (1 + one(0.0)) - 0.5), 0.5)
    out["L0"] = one(0.0).real
    return out


@pytest.fixture(scope="module")
def random_batch():
    rng = np.random.default_rng(20240611)
    loops = [random_loop(rng, m) for m in rng.integers(8, 13, size=24)]
    size = max(len(l[1]) for l in loops)
    # Pad the smaller loops with decoupled stable states so they batch (their residues are 0).
    padded = []
    for a, b, c in loops:
        k = size - len(b)
        a2 = np.zeros((size, size))
        a2[:len(b), :len(b)] = a
        a2[len(b):, len(b):] = np.diag(-np.linspace(0.3, 3.0, k)) if k else a2[len(b):, len(b):]
        padded.append((a2, np.concatenate([b, np.zeros(k)]), np.concatenate([c, np.zeros(k)])))
    return padded, margins_of(*padded)


@pytest.mark.slow
def test_random_loops_against_the_grid(random_batch):
    loops, r = random_batch
    assert r.stable.all() and r.modal.all()
    crossings = 0
    for i, (a, b, c) in enumerate(loops):
        ref = grid_reference(a, b, c)
        wc = finite(r.crossovers[i])
        el = open_loop(a, b, c, wc)
        assert np.all(np.abs(np.abs(el) - 1) < 1e-10)
        assert len(wc) == len(ref["gain"]) and np.allclose(wc, ref["gain"], rtol=1e-9, atol=0)
        pm = 180 + np.degrees(np.angle(el))
        assert finite(r.phase_margins[i]) == pytest.approx(np.where(pm > 180, pm - 360, pm), rel=1e-9, abs=1e-9)
        crossings += len(wc)
        # Gain margins: the nearest factors below and above 1 among the grid's phase crossings.
        lp = np.concatenate([[ref["L0"]], open_loop(a, b, c, ref["phase"]).real]) if len(ref["phase"]) else np.array([ref["L0"]])
        k = -1 / lp
        lower, upper = k[(k >= 1e-6) & (k < 1)], k[(k > 1) & (k <= 1e6)]
        for got, want, wgot in ((r.gain_lower[i], lower.max() if len(lower) else np.nan, r.gain_frequencies[i, 0]),
                                (r.gain_upper[i], upper.min() if len(upper) else np.nan, r.gain_frequencies[i, 1])):
            if np.isnan(want):
                assert np.isnan(got)
                continue
            assert got == pytest.approx(want, rel=1e-9)
            assert abs(open_loop(a, b, c, wgot)[0].imag) <= 1e-10 * abs(open_loop(a, b, c, wgot)[0])
            ev = np.linalg.eigvals(a + (1 - got) * np.outer(b, c))
            assert np.min(np.abs(ev.real)) < 1e-9 * np.abs(ev).max()
        assert 1 / r.disk_alpha[i] == pytest.approx(ref["disk_peak"], rel=1e-8)
    assert crossings > len(loops)                 # the batch has loops with several crossovers


def test_direct_path_agrees(random_batch, monkeypatch):
    """The 2m x 2m path, forced on the same loops, gives the same margins."""
    loops, r = random_batch
    monkeypatch.setattr(margins, "KAPPA_MODAL", -1.0)
    d = margins_of(*loops)
    assert not d.modal.any()
    for name in ("gain_lower", "gain_upper", "gain_frequencies", "crossovers", "phase_margins", "phase_margin",
                 "delay_margin", "disk_alpha"):
        x, y = getattr(r, name), getattr(d, name)
        assert x.shape == y.shape, name
        np.testing.assert_allclose(x, y, rtol=1e-7, atol=1e-9, err_msg=name)


def test_a_batch_is_its_points(random_batch):
    loops, r = random_batch
    for i in (0, 5, 17):
        one = margins_of(loops[i])
        k = one.crossovers.shape[1]
        np.testing.assert_allclose(one.crossovers[0], r.crossovers[i, :k], rtol=1e-13)
        assert np.isnan(r.crossovers[i, k:]).all()
        for name in ("gain_lower", "gain_upper", "phase_margin", "disk_alpha"):
            np.testing.assert_allclose(getattr(one, name)[0], getattr(r, name)[i], rtol=1e-12)


# --------------------------------------------------------------------------- (c) degenerate points

def test_degenerate_points_in_one_batch():
    good = realisation([2.0], [1, 3, 2, 0])
    unstable = realisation([10.0], [1, 3, 2, 0])                 # k = 10 > 6
    small = realisation([0.1], [1, 1])                          # |L| < 1 everywhere
    no_b = (good[0], np.zeros(3), good[2])
    no_c = (good[0], good[1], np.zeros(3))
    nan = (np.full((3, 3), np.nan), good[1], good[2])
    small3 = (np.pad(small[0], ((0, 2), (0, 2))) - np.diag([0, 1, 2.0]), np.pad(small[1], (0, 2)),
              np.pad(small[2], (0, 2)))
    r = margins_of(good, unstable, small3, no_b, no_c, nan)
    assert r.stable.tolist() == [True, False, True, True, True, False]
    assert r.has_loop.tolist() == [True, False, True, False, False, False]
    fields = ("gain_lower", "gain_upper", "phase_margin", "delay_margin", "disk_alpha", "disk_phase")
    for i in (1, 3, 4, 5):
        for name in fields:
            assert np.isnan(getattr(r, name)[i]), (i, name)
        assert np.isnan(r.crossovers[i]).all() and np.isnan(r.disk_gain[i]).all()
    assert np.isfinite(r.phase_margin[0])
    # |L| = 0.1/|jw + 1| < 1: no crossover, no phase or delay margin, gain margins infinite.
    assert np.isnan(r.crossovers[2]).all() and np.isnan(r.phase_margin[2]) and np.isnan(r.delay_margin[2])
    assert np.isnan(r.gain_lower[2]) and np.isnan(r.gain_upper[2])
    assert 1.8 < r.disk_alpha[2] <= 2.0


def test_empty_and_bad_shapes():
    r = loop_margins(np.zeros((0, 4, 4)), np.zeros((0, 4)), np.zeros((0, 4)))
    assert r.crossovers.shape == (0, 0) and r.gain_lower.shape == (0,)
    with pytest.raises(ValueError):
        loop_margins(np.zeros((2, 3, 3)), np.zeros((2, 4)), np.zeros((2, 3)))
    with pytest.raises(ValueError):
        loop_margins(np.zeros((1, 2, 2)), np.zeros((1, 2)), np.zeros((1, 2)), max_factor=1.0)


# --------------------------------------------------------------------------- issue 27, item 5

def _autopilot_with(gains: str):
    from pathlib import Path

    from vehstab.config import parse_config

    text = (Path(__file__).parents[1] / "configs" / "remus100_autopilot.yaml").read_text()
    return parse_config(text.replace("rudder: {psi: 0.8, r: 4, int_psi: 0.04}", f"rudder: {{{gains}}}"))


def test_a_gain_on_surge_keeps_the_margins_of_the_decoupled_loop() -> None:
    """A rudder gain on u (u: 40) crashed analyze with 'Singular matrix': absent crossings
    were evaluated at s = 0, where the open loop's heading integrator has a pole.  At a
    straight cruise surge is decoupled from sway-yaw to first order, so the rudder's loop
    and the closed-loop spectrum are those without the gain: 93.6 deg at 1 m/s
    (docs/physics.md, "Actuators and autopilots")."""
    from vehstab.pipeline.analysis import classify

    base = _autopilot_with("psi: 0.8, r: 4, int_psi: 0.04")
    surge = _autopilot_with("psi: 0.8, r: 4, int_psi: 0.04, u: 40")
    motion = base.motions[1]
    a, b = (classify(cfg.vehicle, motion).layers["closed_loop"] for cfg in (base, surge))
    assert a.verdict[0] == b.verdict[0] == 4                      # asymptotically stable
    assert float(b.growth_rate[0]) == pytest.approx(float(a.growth_rate[0]), rel=1e-9)
    for loop in ("rudder", "stern"):
        for field in ("gain_lower", "phase_margin"):
            x, y = (float(np.asarray(getattr(r.margins[loop], field))[0]) for r in (a, b))
            assert y == pytest.approx(x, rel=1e-8, abs=1e-12, nan_ok=True), (loop, field)   # NaN: "any"
    assert float(np.asarray(b.margins["rudder"].phase_margin)[0]) == pytest.approx(93.64, abs=0.01)


def test_a_layer_that_fails_at_one_point_keeps_every_other_verdict(monkeypatch) -> None:
    """A failure in one layer never erases another's verdict, nor the same layer's at other
    points: the margins kernel made to raise at the largest psi only leaves that point
    without a closed-loop verdict; the ideal and dissipative verdicts stay everywhere."""
    from vehstab.physics.control import Control, Gain
    from vehstab.pipeline.analysis import classify
    import dataclasses

    cfg = _autopilot_with("psi: 0.8, r: 4, int_psi: 0.04")
    control = cfg.vehicle.control
    psi = np.array([0.5, 0.8, 2.0])
    gains = tuple(Gain(g.actuator, g.signal, psi) if g.signal == "psi" else g for g in control.gains)
    vehicle = dataclasses.replace(cfg.vehicle, control=Control(control.shaping, control.actuators, gains))
    real = margins.loop_margins
    seen: list[float] = []

    def failing(a, b, c, **kw):
        seen.extend(np.linalg.norm(c, axis=1))
        if np.max(np.linalg.norm(c, axis=1)) >= limit:    # the psi = 2 point's rudder row
            raise np.linalg.LinAlgError("Singular matrix")
        return real(a, b, c, **kw)
    limit = np.inf
    monkeypatch.setattr(margins, "loop_margins", failing)
    classify(vehicle, cfg.motions[1])
    limit = seen[2]                                   # the rudder loop's row at psi = 2
    assert limit > max(seen[:2])
    batch = classify(vehicle, cfg.motions[1])
    loop = batch.layers["closed_loop"]
    assert list(loop.verdict[:2] >= 0) == [True, True] and loop.verdict[2] < 0
    assert np.all(batch.layers["ideal"].verdict >= 0) and np.all(batch.layers["dissipative"].verdict >= 0)
