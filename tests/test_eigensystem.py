"""stability.eigensystem: the one decomposition the closed loop's verdict, modes and margins
share.  Identities (A V = V diag(q), W V = I), the bit-for-bit claim that a point's
decomposition does not depend on the batch it is in, and the failures it must isolate."""

import numpy as np

from vehstab.stability.closed_loop.margins import loop_margins
from vehstab import repeats
from vehstab.repeats import distinct_rows, same_rows
from vehstab.stability.eigensystem import eigensystem


def _batch(rng, n=40, m=7):
    return rng.standard_normal((n, m, m)) - 3 * np.eye(m)


def test_values_vectors_and_inverse_are_a_decomposition():
    a = _batch(np.random.default_rng(1))
    s = eigensystem(a)
    assert s.regular.all()
    av = a @ s.right
    vq = s.right * s.values[:, None, :]
    assert np.max(np.abs(av - vq)) < 1e-12 * np.max(np.abs(a))
    eye = np.broadcast_to(np.eye(a.shape[-1]), a.shape)
    assert np.max(np.abs(s.left @ s.right - eye)) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(s.right, axis=-2), 1.0, rtol=1e-14)     # unit columns


def test_a_point_is_decomposed_the_same_whatever_its_batch():
    """LAPACK decomposes each matrix of a stack alone: a subset taken from the shared
    decomposition is bit for bit the subset's own, and so are the margins read from it."""
    rng = np.random.default_rng(2)
    a = _batch(rng)
    whole, part = eigensystem(a), eigensystem(a[5:9])
    for field in ("values", "right", "left"):
        assert np.array_equal(getattr(whole.take(np.arange(5, 9)), field), getattr(part, field))
    b, c = rng.standard_normal(a.shape[:2]), rng.standard_normal(a.shape[:2])
    shared, alone = loop_margins(a, b, c, eig=whole), loop_margins(a, b, c)
    for field in ("phase_margin", "gain_lower", "gain_upper", "disk_alpha", "crossovers"):
        assert np.array_equal(np.asarray(getattr(shared, field)), np.asarray(getattr(alone, field)), equal_nan=True)


def test_take_of_every_point_is_the_same_object():
    s = eigensystem(_batch(np.random.default_rng(3), n=4))
    assert s.take(np.arange(4)) is s
    assert s.take(np.array([1, 0, 2, 3])) is not s


def test_a_non_finite_matrix_fails_alone():
    a = _batch(np.random.default_rng(4), n=5)
    a[2, 0, 0] = np.nan
    a[3, 1, 1] = np.inf
    s = eigensystem(a)
    assert np.isnan(s.values[[2, 3]]).all() and not s.regular[[2, 3]].any()
    assert np.isfinite(s.values[[0, 1, 4]]).all() and s.regular[[0, 1, 4]].all()
    np.testing.assert_array_equal(s.values[4], eigensystem(a[4:5]).values[0])


def test_a_defective_matrix_has_no_inverse_of_its_eigenvectors_and_the_margins_take_the_direct_path():
    """A Jordan block: LAPACK returns two parallel eigenvectors, V is singular (or its
    inverse not finite), so ``regular`` is False there; the margins of a loop around it
    then come from the direct path, and still equal those of the same loop slightly
    perturbed off the defective point."""
    jordan = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -2.0]])
    s = eigensystem(jordan[None])
    kappa = np.linalg.norm(s.left, axis=-1) if s.regular[0] else np.inf
    assert not s.regular[0] or np.max(kappa) > 1e7
    b, c = np.array([[0.0, 1.0, 1.0]]), np.array([[2.0, 0.5, 1.0]])
    r = loop_margins(jordan[None], b, c)
    assert not r.modal[0]
    near = jordan.copy()
    near[1, 0] = -1e-6                                 # eigenvalues -1 +- 1e-3 i: simple, kappa ~ 1e3
    r2 = loop_margins(near[None], b, c)
    np.testing.assert_allclose(r.phase_margin, r2.phase_margin, rtol=1e-4)
    np.testing.assert_allclose(r.disk_alpha, r2.disk_alpha, rtol=1e-4)


def _two_planes(rng, n):
    """Closed loops whose states {0, 2, 4} and {1, 3} have no entry between them (the
    lateral and vertical planes of a straight cruise, interleaved)."""
    a = np.zeros((n, 5, 5))
    for plane in ([0, 2, 4], [1, 3]):
        a[np.ix_(range(n), plane, plane)] = rng.standard_normal((n, len(plane), len(plane))) - 2 * np.eye(len(plane))
    return a


def test_decoupled_planes_are_decomposed_apart_and_exactly():
    """The blocks' eigenvalues are those of the whole matrix (to round-off), and each
    eigenvector is exactly zero on the other plane: a mode of one plane has no
    participation in the other, not 1e-31 of it."""
    rng = np.random.default_rng(5)
    a = _two_planes(rng, 30)
    s = eigensystem(a)
    full = np.linalg.eigvals(a)
    for i in range(len(a)):
        np.testing.assert_allclose(np.sort_complex(s.values[i]), np.sort_complex(full[i]), rtol=1e-12, atol=1e-13)
    lateral = np.array([0, 2, 4])
    for i in range(len(a)):
        for k in range(5):
            on = np.abs(s.right[i, :, k]) > 0
            assert set(np.flatnonzero(on)) <= set(lateral) or not (set(np.flatnonzero(on)) & set(lateral))
    eye = np.broadcast_to(np.eye(5), a.shape)
    assert np.max(np.abs(s.left @ s.right - eye)) < 1e-12
    assert np.max(np.abs(a @ s.right - s.right * s.values[:, None, :])) < 1e-12


def test_points_with_different_patterns_in_one_batch_are_each_decomposed_as_alone():
    rng = np.random.default_rng(6)
    a = np.concatenate([_two_planes(rng, 3), rng.standard_normal((3, 5, 5)) - 2 * np.eye(5)])
    a = a[[0, 3, 1, 4, 2, 5]]
    whole = eigensystem(a)
    for i in range(len(a)):
        alone = eigensystem(a[i:i + 1])
        for field in ("values", "right", "left"):
            assert np.array_equal(getattr(whole, field)[i], getattr(alone, field)[0])


def test_same_rows_groups_as_unique_does():
    """One group per distinct row, each ascending, together every row once: as
    ``np.unique(axis=0, return_inverse=True)`` groups them (which cost ~10 ms a block)."""
    rng = np.random.default_rng(8)
    for keys in (rng.integers(0, 3, (500, 4)).astype(np.uint8), np.zeros((7, 3), np.uint8),
                 np.array([[1, 0], [0, 1], [1, 0]], np.uint8)):
        groups = same_rows(keys)
        distinct, inverse = np.unique(keys, axis=0, return_inverse=True)
        expected = sorted(np.flatnonzero(inverse.reshape(-1) == g).tolist() for g in range(len(distinct)))
        assert sorted(g.tolist() for g in groups) == expected
        assert all(np.all(np.diff(g) > 0) for g in groups)


def test_distinct_rows_groups_rows_by_their_bits():
    """first holds the lowest index of each distinct row, x[first][inverse] is x for every
    array given, and a row repeats only where all its arrays repeat; -0.0 is not 0.0 (a
    repeat decomposed twice costs time, never a wrong row), NaN rows repeat by their bits;
    None where nothing repeats."""
    rng = np.random.default_rng(9)
    base = rng.standard_normal((6, 4))
    pick = rng.integers(0, 6, 200)
    x = base[pick]
    z = (base[:, :2] + 1j * base[:, 2:])[pick]
    first, inverse = distinct_rows(x, z)
    assert np.array_equal(x[first][inverse], x) and np.array_equal(z[first][inverse], z)
    assert len(first) == len(np.unique(pick))
    assert all(first[g] == np.flatnonzero(inverse == g)[0] for g in range(len(first)))
    other = z.copy()
    other[7] += 1.0                                   # row 7 differs in its second array only
    first2, inverse2 = distinct_rows(x, other)
    assert len(first2) == len(first) + (np.sum(pick == pick[7]) > 1)
    assert np.array_equal(other[first2][inverse2], other)
    assert distinct_rows(base) is None and distinct_rows(base[:1]) is None
    signed = np.array([[0.0, 1.0], [-0.0, 1.0], [np.nan, 2.0], [np.nan, 2.0]])
    first, inverse = distinct_rows(signed)
    assert sorted(first.tolist()) == [0, 1, 2] and len(set(inverse[:3].tolist())) == 3 and inverse[3] == inverse[2]


def test_a_hash_collision_shares_nothing(monkeypatch):
    """Every row hashed alike (all multipliers 0): the exact comparison refuses the groups."""
    monkeypatch.setattr(repeats, "_HASH", np.zeros_like(repeats._HASH))
    x = np.array([[1.0, 2.0], [1.0, 2.0], [3.0, 4.0]])
    assert distinct_rows(x) is None
    monkeypatch.undo()
    assert distinct_rows(x)[1].tolist() == [0, 0, 1]


def test_repeated_matrices_are_decomposed_once_and_as_alone(monkeypatch):
    """A batch in which matrices repeat (a schedule's depth plane at every heading gain):
    LAPACK sees each distinct one once, and every point's values, vectors, inverse and
    margins are bit for bit those of its matrix alone."""
    rng = np.random.default_rng(10)
    a = _batch(rng, n=5, m=6)[rng.integers(0, 5, 60)]
    b, c = rng.standard_normal((5, 6))[rng.integers(0, 5, 60)], rng.standard_normal((5, 6))[rng.integers(0, 5, 60)]
    seen = []
    eig = np.linalg.eig

    def counted(m):
        seen.append(len(m))
        return eig(m)

    monkeypatch.setattr(np.linalg, "eig", counted)
    whole = eigensystem(a)
    assert seen == [len(np.unique(a.reshape(60, -1), axis=0))]
    monkeypatch.undo()
    shared = loop_margins(a, b, c, eig=whole)
    for i in range(0, 60, 7):
        alone = eigensystem(a[i:i + 1])
        for field in ("values", "right", "left"):
            assert np.array_equal(getattr(whole, field)[i], getattr(alone, field)[0])
        own = loop_margins(a[i:i + 1], b[i:i + 1], c[i:i + 1])
        for field in ("phase_margin", "gain_lower", "gain_upper", "disk_alpha", "delay_margin"):
            assert np.array_equal(getattr(shared, field)[i:i + 1], getattr(own, field), equal_nan=True), (i, field)
