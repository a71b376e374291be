"""Wrapping over the sphere, the cylinder and the ellipsoid (core wrap.c, compiled alone and called directly),
checked against independent oracles: tangency, the shortest path found by numerical minimisation over the
surface, the pull at an end along the path's free segment (the length's gradient), continuity at the onset of
wrapping."""

import ctypes
import re
import subprocess

import numpy as np
import pytest
from scipy.optimize import minimize
from support import REPO

SRC = REPO / "shoulder_fmu" / "core"


def header_constant(name: str) -> int:
    """A #define of the core's headers: the sizes the ctypes layouts below must match."""
    for header in (SRC / "src" / "sm_internal.h", SRC / "include" / "shoulder.h"):
        found = re.search(rf"#define {name}\s+(\d+)", header.read_text())
        if found:
            return int(found.group(1))
    raise LookupError(name)


MAXPATH = header_constant("SM_MAXPATH")
WARM = header_constant("SM_WRAP_WARM")
ARC = 6


class WrapPath(ctypes.Structure):
    _fields_ = [
        ("t0", ctypes.c_double * 3),
        ("t1", ctypes.c_double * 3),
        ("length", ctypes.c_double),
        ("arc_length", ctypes.c_double),
        ("narc", ctypes.c_int),
        ("arc", (ctypes.c_double * 3) * MAXPATH),
    ]


@pytest.fixture(scope="module")
def wrap(tmp_path_factory):
    lib = tmp_path_factory.mktemp("wrap") / "libwrap.so"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-shared",
            "-fPIC",
            f"-I{SRC / 'include'}",
            f"-I{SRC / 'src'}",
            str(SRC / "src" / "wrap.c"),
            "-o",
            str(lib),
            "-lm",
        ],
        check=True,
    )
    so = ctypes.CDLL(str(lib))
    v3 = ctypes.c_double * 3
    so.sm_wrap_sphere.argtypes = [ctypes.POINTER(WrapPath), v3, v3, v3, ctypes.c_double, ctypes.c_int]
    so.sm_wrap_cylinder.argtypes = [
        ctypes.POINTER(WrapPath),
        v3,
        v3,
        v3,
        v3,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_void_p,
        ctypes.c_int,
    ]

    def sphere(a, b, c, r):
        w = WrapPath()
        hit = so.sm_wrap_sphere(ctypes.byref(w), v3(*a), v3(*b), v3(*c), r, ARC)
        return hit, w

    def cylinder(a, b, c, axis, r, side=None, half_length=0.0):
        w = WrapPath()
        side = None if side is None else ctypes.cast(v3(*side), ctypes.c_void_p)
        hit = so.sm_wrap_cylinder(ctypes.byref(w), v3(*a), v3(*b), v3(*c), v3(*axis), r, half_length, side, ARC)
        return hit, w

    return sphere, cylinder


@pytest.fixture(scope="module")
def ellipsoid(wrap, tmp_path_factory):
    so = ctypes.CDLL(str(next(tmp_path_factory.getbasetemp().glob("wrap*/libwrap.so"))))
    v3, m9, warm_t = ctypes.c_double * 3, ctypes.c_double * 9, ctypes.c_double * WARM
    so.sm_wrap_ellipsoid.argtypes = [ctypes.POINTER(WrapPath), v3, v3, v3, m9, v3, ctypes.POINTER(warm_t), ctypes.c_int]

    def solve(a, b, radii, axes=None, c=None, warm=None):
        axes, c = np.eye(3) if axes is None else axes, np.zeros(3) if c is None else c
        w = WrapPath()
        state = warm_t(*(warm if warm is not None else np.zeros(WARM)))
        hit = so.sm_wrap_ellipsoid(
            ctypes.byref(w), v3(*a), v3(*b), v3(*c), m9(*np.ravel(axes)), v3(*radii), ctypes.byref(state), ARC
        )
        return hit, w, np.array(state)

    return solve


def polyline(a, w, b):
    return np.array([a, list(w.t0), *[list(w.arc[k]) for k in range(w.narc)], list(w.t1), b])


def shortest_over_sphere(a, b, c, r, n=6, seed=0):
    """Numerical oracle: the shortest path a -> n points on the sphere -> b, with great-circle arcs between the
    surface points and the end segments required not to enter the sphere (each end sees its first point)."""
    a, b, c = (np.asarray(v, float) for v in (a, b, c))

    def points(x):
        th, ph = x[:n], x[n:]
        return c + r * np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])

    def length(x):
        s = points(x)
        u = (s - c) / r
        arcs = r * np.arccos(np.clip(np.sum(u[1:] * u[:-1], axis=1), -1, 1)).sum()
        return np.linalg.norm(s[0] - a) + arcs + np.linalg.norm(b - s[-1])

    def visible(x):  # >= 0 when the end segment leaves the surface outward
        s = points(x)
        return np.array([np.dot(s[0] - c, a - s[0]), np.dot(s[-1] - c, b - s[-1])])

    rng = np.random.default_rng(seed)
    best = np.inf
    for _ in range(6):
        # start from points along the great circle through a and b, perturbed
        ua, ub = (a - c) / np.linalg.norm(a - c), (b - c) / np.linalg.norm(b - c)
        t = np.linspace(0.2, 0.8, n)[:, None]
        g = (1 - t) * ua + t * ub + 0.3 * rng.normal(size=(n, 3))
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        x0 = np.r_[np.arccos(g[:, 2]), np.arctan2(g[:, 1], g[:, 0])]
        res = minimize(
            length,
            x0,
            constraints=[{"type": "ineq", "fun": visible}],
            method="SLSQP",
            options={"maxiter": 500, "ftol": 1e-12},
        )
        if res.success and np.all(visible(res.x) > -1e-9):
            best = min(best, length(res.x))
    return best


def test_sphere_path_that_clears_the_obstacle_is_straight(wrap):
    sphere, _ = wrap
    hit, _ = sphere([0.1, 0.05, 0.0], [-0.1, 0.05, 0.01], [0, 0, 0], 0.04)
    assert hit == 0


@pytest.mark.parametrize("obstacle", ["sphere", "cylinder"])
def test_an_end_moving_into_the_obstacle_keeps_the_path_continuous(wrap, obstacle):
    """An attachment brought inside the obstacle is taken to lie on it (the radius shrinks to its distance):
    flagged 2, and the length changes continuously as the end crosses the surface."""
    sphere, cylinder = wrap
    c, r, axis, b = np.zeros(3), 0.04, np.array([0.0, 0.0, 1.0]), np.array([-0.1, 0.01, 0.02])
    lengths, hits = [], []
    for d in np.linspace(1.2 * r, 0.8 * r, 801):
        a = np.array([d, 0.0, 0.0])
        hit, w = sphere(a, b, c, r) if obstacle == "sphere" else cylinder(a, b, c, axis, r)
        hits.append(hit)
        lengths.append(w.length)
    assert hits[0] == 1 and hits[-1] == 2
    assert np.max(np.abs(np.diff(lengths))) < 3 * 0.4 * r / 800  # Lipschitz: no jump


@pytest.mark.parametrize("b", [[-0.1, 0.01, 0.02], [-0.05, -0.06, 0.03], [-0.07, -0.06, 0.01]])
def test_wrapped_sphere_path_is_tangent_longer_than_straight_and_shortest(wrap, b):
    sphere, _ = wrap
    a, c, r = np.array([0.09, 0.0, 0.0]), np.zeros(3), 0.04
    hit, w = sphere(a, b, c, r)
    assert hit == 1
    t0, t1 = np.array(w.t0), np.array(w.t1)
    for t, end in ((t0, a), (t1, np.array(b))):
        assert np.linalg.norm(t - c) == pytest.approx(r, abs=1e-12)
        assert np.dot(t - c, end - t) == pytest.approx(0.0, abs=1e-12)  # the free segment is tangent
    path = polyline(a, w, b)
    assert np.all(np.linalg.norm(path[1:-1] - c, axis=1) == pytest.approx(r, abs=1e-12))  # the arc lies on it
    assert w.length > np.linalg.norm(np.array(b) - a)
    # the polyline's length approaches the exact length from below
    assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) <= w.length + 1e-12
    oracle = shortest_over_sphere(a, b, c, r)
    assert w.length <= oracle + 1e-7
    assert w.length == pytest.approx(oracle, rel=1e-5)


def shortest_over_cylinder(a, b, c, axis, r, n=6):
    """Numerical oracle on the cylinder: a -> n surface points -> b with helical geodesics between neighbours
    (unrolled: straight) and the end segments leaving the surface outward."""
    a, b, c, k = (np.asarray(v, float) for v in (a, b, c, axis))
    e1 = (a - c) - np.dot(a - c, k) * k
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(k, e1)

    def points(x):
        ph, h = x[:n], x[n:]
        return c + r * (np.cos(ph)[:, None] * e1 + np.sin(ph)[:, None] * e2) + h[:, None] * k

    def length(x):
        ph, h = x[:n], x[n:]
        s = points(x)
        inner = np.sqrt((r * np.diff(ph)) ** 2 + np.diff(h) ** 2).sum()
        return np.linalg.norm(s[0] - a) + inner + np.linalg.norm(b - s[-1])

    def visible(x):
        s = points(x)
        radial = lambda p: (p - c) - np.dot(p - c, k) * k  # noqa: E731
        return np.array([np.dot(radial(s[0]), a - s[0]), np.dot(radial(s[-1]), b - s[-1])])

    best = np.inf
    pb = (b - c) - np.dot(b - c, k) * k
    phb = np.arctan2(np.dot(pb, e2), np.dot(pb, e1))
    for sign in (1, -1):  # both ways round
        target = phb if np.sign(phb) == sign else phb + sign * 2 * np.pi
        x0 = np.r_[np.linspace(0.1, 0.9, n) * target, np.linspace(np.dot(a - c, k), np.dot(b - c, k), n)]
        res = minimize(
            length,
            x0,
            constraints=[{"type": "ineq", "fun": visible}],
            method="SLSQP",
            options={"maxiter": 500, "ftol": 1e-13},
        )
        if res.success and np.all(visible(res.x) > -1e-9):
            best = min(best, length(res.x))
    return best


def test_cylinder_wrap_is_the_shortest_helix(wrap):
    _, cylinder = wrap
    axis = np.array([0.0, 0.2, 1.0]) / np.linalg.norm([0.0, 0.2, 1.0])
    c, r = np.array([0.0, 0.0, 0.0]), 0.07
    a, b = np.array([-0.12, -0.03, 0.05]), np.array([0.08, 0.05, -0.04])
    hit, w = cylinder(a, b, c, axis, r)
    assert hit == 1
    radial = lambda p: (p - c) - np.dot(p - c, axis) * axis  # noqa: E731
    for t, end in ((np.array(w.t0), a), (np.array(w.t1), b)):
        assert np.linalg.norm(radial(t)) == pytest.approx(r, abs=1e-12)
        assert np.dot(radial(t), end - t) == pytest.approx(0.0, abs=1e-12)
    assert w.length > np.linalg.norm(b - a)
    oracle = shortest_over_cylinder(a, b, c, axis, r)
    assert w.length <= oracle + 1e-7
    assert w.length == pytest.approx(oracle, rel=1e-5)
    # clearing the cylinder: unchanged
    assert cylinder(a, a + np.array([0.0, -0.1, 0.2]), c, axis, r)[0] == 0


@pytest.mark.parametrize("obstacle", ["sphere", "cylinder"])
def test_length_and_end_directions_are_continuous_through_the_onset(wrap, obstacle):
    sphere, cylinder = wrap
    c, r, axis = np.zeros(3), 0.04, np.array([0.0, 0.0, 1.0])
    a = np.array([0.1, 0.0, 0.0])
    lengths, dirs, hits = [], [], []
    for y in np.linspace(0.02, 0.14, 1201):  # b sweeps from behind the obstacle to clear of it
        b = np.array([-0.1, y, 0.03])
        hit, w = sphere(a, b, c, r) if obstacle == "sphere" else cylinder(a, b, c, axis, r)
        first = np.array(w.t0) if hit else b
        hits.append(hit)
        lengths.append(w.length if hit else np.linalg.norm(b - a))
        dirs.append((first - a) / np.linalg.norm(first - a))
    hits, lengths, dirs = np.array(hits), np.array(lengths), np.array(dirs)
    assert hits[0] == 1 and hits[-1] == 0  # the sweep passes through the onset
    step = 0.12 / 1200
    assert np.max(np.abs(np.diff(lengths))) < 1.01 * step  # |dL/dy| <= 1: no jump
    assert np.max(np.linalg.norm(np.diff(dirs, axis=0), axis=1)) < 20 * step / 0.1


def test_cylinder_with_a_prescribed_side_is_passed_on_that_side_continuously(wrap):
    """The elbow cylinder: flexors pass in front of it, extensors behind. As the straight line sweeps from the
    allowed side across the axis to the other side, the path starts wrapping at the tangent onset, keeps to the
    allowed side (the long way round if need be) and its length stays continuous."""
    _, cylinder = wrap
    c, r, axis = np.zeros(3), 0.016, np.array([0.0, 0.0, 1.0])
    a = np.array([0.12, 0.0, 0.01])
    lengths, hits = [], []
    for y in np.linspace(0.05, -0.05, 2001):
        b = np.array([-0.10, y, -0.02])
        hit, w = cylinder(a, b, c, axis, r, side=[0.0, 1.0, 0.0])
        hits.append(hit)
        lengths.append(w.length if hit else np.linalg.norm(b - a))
        if hit:
            assert w.t0[1] > -1e-12 and w.t1[1] > -1e-12  # on the allowed (+y) side
            assert all(w.arc[k][1] > 0 for k in range(w.narc))
    hits = np.array(hits)
    assert hits[0] == 0 and hits[-1] == 1
    assert np.max(np.abs(np.diff(lengths))) < 1.01 * 0.1 / 2000


def shortest_over_ellipsoid(a, b, radii, t0, t1, n=40):
    """Numerical oracle: a -> n points on the ellipsoid -> b, the points free on the surface (two angles each),
    started on the straight line between the given tangent points and minimised by BFGS."""
    a, b, r = (np.asarray(v, float) for v in (a, b, radii))

    def points(x):
        th, ph = x[:n], x[n:]
        return r * np.column_stack([np.cos(th) * np.sin(ph), np.sin(th) * np.sin(ph), np.cos(ph)])

    guess = np.linspace(0, 1, n)[:, None] * (np.asarray(t1) - t0) + t0
    y = guess / r
    x0 = np.r_[np.arctan2(y[:, 1], y[:, 0]), np.arccos(np.clip(y[:, 2] / np.linalg.norm(y, axis=1), -1, 1))]

    def length(x):
        s = points(x)
        return np.linalg.norm(s[0] - a) + np.linalg.norm(np.diff(s, axis=0), axis=1).sum() + np.linalg.norm(b - s[-1])

    return minimize(length, x0, method="BFGS", options={"gtol": 1e-12, "maxiter": 20000}).fun


def ellipsoid_cases(radii, count, seed):
    rng = np.random.default_rng(seed)
    while count:
        a = rng.normal(size=3)
        b = rng.normal(size=3)
        a, b = (v / np.linalg.norm(v / radii) * rng.uniform(1.2, 2.5) for v in (a, b))
        line = a + np.linspace(0, 1, 200)[:, None] * (b - a)
        if np.min(np.linalg.norm(line / radii, axis=1)) < 0.9:
            count -= 1
            yield a, b


@pytest.mark.parametrize("radii", [(0.0403, 0.0906, 0.030), (0.074, 0.17, 0.0705)])  # deltoid, thorax wraps
def test_ellipsoid_wrap_is_the_shortest_path_and_pulls_along_its_free_segments(ellipsoid, radii):
    """The source models' ellipsoid wraps compute the shortest path in a plane through both ends; the core's is the
    shortest path on the surface (a geodesic between the lines from the ends): no longer than a dense numerical
    minimisation over the surface, and its length's gradient at each end is minus the free segment's direction,
    which makes the moment arms r x u the length derivatives (a planar path's are not)."""
    radii = np.array(radii)
    for a, b in ellipsoid_cases(radii, 5, seed=3):
        hit, w, warm = ellipsoid(a, b, radii)
        assert hit == 1
        t0, t1 = np.array(w.t0), np.array(w.t1)
        for t, end, integrated in ((t0, a, False), (t1, b, True)):
            # t1 ends the integrated geodesic: on the surface within the integration error
            assert np.linalg.norm(t / radii) == pytest.approx(1.0, abs=1e-5 if integrated else 1e-12)
            assert np.dot(t / radii**2, end - t) == pytest.approx(0.0, abs=1e-5)  # the free segment is tangent
        oracle = shortest_over_ellipsoid(a, b, radii, t0, t1, n=60)
        # the oracle's 60 chords cut the corners of the arc (by up to a few micrometres here): a lower bound
        assert oracle - 1e-7 <= w.length <= oracle + 4e-6  # (and the geodesic's integration error, ~1e-8 m)
        h = 1e-6
        for end, tangent, moving_a in ((a, t0, True), (b, t1, False)):
            gradient = np.zeros(3)
            for k in range(3):
                e = np.zeros(3)
                e[k] = h
                plus = ellipsoid(a + e, b, radii, warm=warm) if moving_a else ellipsoid(a, b + e, radii, warm=warm)
                minus = ellipsoid(a - e, b, radii, warm=warm) if moving_a else ellipsoid(a, b - e, radii, warm=warm)
                gradient[k] = (plus[1].length - minus[1].length) / (2 * h)
            u = (tangent - end) / np.linalg.norm(tangent - end)
            assert np.linalg.norm(gradient + u) < 5e-5  # the integrated geodesic: to its step error


def test_ellipsoid_wrap_is_continuous_through_the_onset_and_in_any_orientation(ellipsoid):
    radii = np.array([0.05, 0.08, 0.04])
    a = np.array([0.1, 0.0, 0.0])
    lengths, hits, warm = [], [], None
    for z in np.linspace(0.0, 0.12, 1201):  # b rises from behind the ellipsoid until the line clears it
        b = np.array([-0.1, 0.01, z])
        hit, w, warm = ellipsoid(a, b, radii, warm=warm)
        hits.append(hit)
        lengths.append(w.length if hit else np.linalg.norm(b - a))
    hits = np.array(hits)
    assert hits[0] == 1 and hits[-1] == 0
    assert np.max(np.abs(np.diff(lengths))) < 1.01 * 0.12 / 1200
    # the same path with the ellipsoid turned and moved: the length does not depend on the frame
    R = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    c = np.array([0.3, -0.2, 1.1])
    b = np.array([-0.1, 0.01, 0.02])
    plain = ellipsoid(a, b, radii)[1].length
    moved = ellipsoid(c + R.T @ a, c + R.T @ b, radii, axes=R, c=c)[1].length
    assert moved == pytest.approx(plain, abs=1e-12)


def test_bounded_cylinder_wraps_only_when_an_end_lies_within_its_length(wrap):
    """As the source models' cylinders (checked against OpenSim 4.6): a path whose two ends both lie beyond the
    cylinder's ends, on one side or on opposite sides, does not wrap it."""
    _, cylinder = wrap
    c, axis, r, half = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.02, 0.05
    assert cylinder([-0.1, 0.0, 0.04], [0.1, 0.0, 0.2], c, axis, r, half_length=half)[0] == 1
    assert cylinder([-0.1, 0.0, 0.06], [0.1, 0.0, 0.2], c, axis, r, half_length=half)[0] == 0
    assert cylinder([-0.1, 0.0, 0.06], [0.1, 0.0, -0.06], c, axis, r, half_length=half)[0] == 0
    assert cylinder([-0.1, 0.0, 0.06], [0.1, 0.0, -0.06], c, axis, r)[0] == 1  # unbounded
