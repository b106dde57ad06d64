"""The n-link planar arm: kinematics, Jacobians, exact c-space labels, control of n joints."""

from __future__ import annotations

import dataclasses
import hashlib
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.arm import PlanarArm, TwoLinkArm, problem_a, problem_b, problem_chair
from resistgrid.control import contact_torque, equipotential_velocity, map_update, simulate

# -- an exact reference: the separating-axis test in rational arithmetic --------------------


def _corners(rect):
    x0, y0, x1, y1 = rect
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _sat_gaps(a, b, rect):
    """Signed gaps between segment ``a b`` and a closed box along the separating axes
    (x, y and the segment's normal), exact: a positive gap separates them, and they
    meet iff no gap is positive.  The normal gap comes with its squared scale
    ``|b - a|^2``: the true gap is ``g / |b - a|``."""
    ax, ay, bx, by = (Fraction(v) for v in (*a, *b))
    x0, y0, x1, y1 = (Fraction(v) for v in rect)
    gx = max(x0 - max(ax, bx), min(ax, bx) - x1)
    gy = max(y0 - max(ay, by), min(ay, by) - y1)
    dx, dy = bx - ax, by - ay
    side = [dx * (cy - ay) - dy * (cx - ax) for cx, cy in _corners((x0, y0, x1, y1))]
    gn = max(min(side), -max(side))
    return gx, gy, gn, dx * dx + dy * dy


def _exact_hit(a, b, rect, eps):
    """True / False where the segment meets the box / misses it by more than ``eps``
    either way (every separating axis overlapping by more than ``eps``, or one
    separating by more than ``eps``); None in between, where rounding decides."""
    gx, gy, gn, d2 = _sat_gaps(a, b, rect)
    e = Fraction(eps)
    normal_gap_above = gn > 0 and gn * gn > e * e * d2  # gn / |d| > eps
    if gx > e or gy > e or normal_gap_above:
        return False
    normal_overlap = gn < 0 and gn * gn > e * e * d2     # gn / |d| < -eps
    if gx < -e and gy < -e and normal_overlap:
        return True
    return None


def _exact_dist2(a, b, rect):
    """Exact squared distance between segment ``a b`` and a closed box (0 if they meet)."""
    gx, gy, gn, _ = _sat_gaps(a, b, rect)
    if gx <= 0 and gy <= 0 and gn <= 0:
        return Fraction(0)
    ax, ay, bx, by = (Fraction(v) for v in (*a, *b))
    x0, y0, x1, y1 = (Fraction(v) for v in rect)
    best = []
    for px, py in ((ax, ay), (bx, by)):  # end points against the box
        cx, cy = min(max(px, x0), x1), min(max(py, y0), y1)
        best.append((px - cx) ** 2 + (py - cy) ** 2)
    dx, dy = bx - ax, by - ay
    for cx, cy in _corners((x0, y0, x1, y1)):  # corners against the segment
        t = min(max(((cx - ax) * dx + (cy - ay) * dy) / (dx * dx + dy * dy), 0), 1)
        best.append((ax + t * dx - cx) ** 2 + (ay + t * dy - cy) ** 2)
    return min(best)


def _joints_plain(base, lengths, q):
    """Joint positions in plain Python floats: each angle relative to the last link."""
    x, y = base
    phi = 0.0
    pts = [(x, y)]
    for theta, ell in zip(q, lengths):
        phi += theta
        x, y = x + ell * math.cos(phi), y + ell * math.sin(phi)
        pts.append((x, y))
    return pts


def _centre(i, n):
    return -math.pi + (i + 0.5) * 2 * math.pi / n


#: A three-link arm among boxes around it, the base left free.
ARM3 = PlanarArm([1.0, 0.8, 0.6], base=(0.1, -0.2))
RECTS3 = [(0.9, -0.6, 1.3, 0.1), (-1.4, 0.5, -0.9, 0.8), (-0.3, 1.2, 0.4, 1.5),
          (0.3, -1.8, 0.9, -1.2), (-2.2, -1.0, -1.7, 0.3), (1.6, 0.9, 1.9, 1.6),
          (-0.9, -1.4, -0.6, -1.1)]
GOAL3 = (0.8, 0.9, 1.4, 1.4)


def _sample_cells(shape, count, seed):
    rng = np.random.default_rng(seed)
    return [tuple(int(rng.integers(m)) for m in shape) for _ in range(count)]


@pytest.fixture(scope="module")
def grid3():
    return ARM3.cspace(RECTS3, GOAL3, resolution=(20, 24, 28))


def test_cspace_labels_match_an_exact_separating_axis_test(grid3):
    shape = grid3.shape
    assert shape == (20, 24, 28)
    counts = {"obstacle": 0, "free": 0, "goal": 0, "ambiguous": 0}
    for cell in _sample_cells(shape, 400, seed=11):
        q = [_centre(i, n) for i, n in zip(cell, shape)]
        pts = _joints_plain(ARM3.base, ARM3.lengths, q)
        verdicts = [_exact_hit(pts[k], pts[k + 1], r, 1e-9)
                    for k in range(3) for r in RECTS3]
        if None in verdicts:
            counts["ambiguous"] += 1
            continue
        hit = any(verdicts)
        tx, ty = pts[-1]
        at_goal = GOAL3[0] <= tx <= GOAL3[2] and GOAL3[1] <= ty <= GOAL3[3]
        want = rg.OBSTACLE if hit else (rg.GOAL if at_goal else rg.FREE)
        assert grid3.labels[cell] == want, (cell, q)
        counts["obstacle" if hit else ("goal" if at_goal else "free")] += 1
    assert counts["ambiguous"] <= 2
    assert counts["obstacle"] > 60 and counts["free"] > 60  # both sides are exercised
    # the goal is a few cells of the torus: check every one of them, and the cells
    # whose tip is in it but a link is not free
    goal_cells = np.argwhere(grid3.labels == rg.GOAL)
    assert len(goal_cells) > 0
    for cell in map(tuple, goal_cells[:: max(1, len(goal_cells) // 40)]):
        tx, ty = _joints_plain(ARM3.base, ARM3.lengths,
                               [_centre(i, n) for i, n in zip(cell, shape)])[-1]
        assert GOAL3[0] - 1e-12 <= tx <= GOAL3[2] + 1e-12
        assert GOAL3[1] - 1e-12 <= ty <= GOAL3[3] + 1e-12


def test_cspace_margin_matches_the_exact_distance():
    m = 0.12
    shape = (16, 18, 20)
    grid = ARM3.cspace(RECTS3, resolution=shape, margin=m)
    plain = ARM3.cspace(RECTS3, resolution=shape)
    obs, obs0 = grid.labels == rg.OBSTACLE, plain.labels == rg.OBSTACLE
    assert np.all(obs[obs0]) and obs.sum() > obs0.sum()
    near = 0
    m2, tol = Fraction(m) ** 2, Fraction(1, 10**9)
    for cell in _sample_cells(shape, 200, seed=5):
        pts = _joints_plain(ARM3.base, ARM3.lengths,
                            [_centre(i, n) for i, n in zip(cell, shape)])
        d2 = min(_exact_dist2(pts[k], pts[k + 1], r) for k in range(3) for r in RECTS3)
        if abs(d2 - m2) <= tol:
            continue
        assert obs[cell] == (d2 < m2), cell
        near += 0 < d2 < m2
    assert near > 5  # cells that only the margin makes obstacles were checked


def test_cspace_sweep_agrees_with_the_broadcast_collision_test(monkeypatch):
    """The link-by-link sweep over prefix grids, with its bounding-box cull, gives the
    labels of testing every link of every cell-centre configuration; and so it does
    with chunks that cut the prefix grids anywhere."""
    import resistgrid.arm._cspace as cspace_mod

    shape = (9, 11, 13)
    q = ARM3.configurations(shape)
    assert q.shape == shape + (3,)
    for margin in (0.0, 0.07):
        want = ARM3.collides(q, RECTS3, margin=margin)
        goal = ARM3.tip_in(q, GOAL3) & ~want
        grid = ARM3.cspace(RECTS3, GOAL3, resolution=shape, margin=margin)
        np.testing.assert_array_equal(grid.labels == rg.OBSTACLE, want)
        np.testing.assert_array_equal(grid.labels == rg.GOAL, goal)
        monkeypatch.setattr(cspace_mod, "CHUNK_CELLS", 37)
        small = ARM3.cspace(RECTS3, GOAL3, resolution=shape, margin=margin)
        monkeypatch.undo()
        np.testing.assert_array_equal(small.labels, grid.labels)


def test_cspace_grid_geometry_and_singular_sources():
    arm = PlanarArm([1.0, 0.7, 0.4, 0.3])
    shape = (6, 8, 10, 12)
    g = arm.cspace([(1.5, -0.3, 2.2, 0.3)], (-1.0, 0.4, -0.4, 1.0), resolution=shape,
                   singular_sources=True)
    assert g.shape == shape and g.periodic == (True,) * 4
    np.testing.assert_allclose(g.spacing, [2 * np.pi / n for n in shape])
    np.testing.assert_allclose(g.origin, [-np.pi] * 4)
    # SOURCE cells: joints 1..3 in the cells holding 0 and -pi (all links aligned)
    src = g.labels == rg.SOURCE
    sing = np.zeros(shape, dtype=bool)
    sing[np.ix_(range(6), [0, 4], [0, 5], [0, 6])] = True
    free = np.isin(g.labels, (rg.FREE, rg.SOURCE))
    np.testing.assert_array_equal(src, sing & free)
    # each holds, within half a cell, a configuration where the tip Jacobian has rank 1
    q = arm.configurations(shape)[src]
    snapped = q.copy()
    snapped[:, 1:] = np.where(np.abs(q[:, 1:]) < np.pi / 2, 0.0, -np.pi)
    h = 2 * np.pi / np.asarray(shape)
    assert np.all(np.abs(q[:, 1:] - snapped[:, 1:]) <= h[1:] / 2 + 1e-12)
    sv = np.linalg.svd(arm.jacobian(snapped), compute_uv=False)
    assert np.all(sv[:, 1] <= 1e-12 * sv[:, 0]) and np.all(sv[:, 0] > 0.1)


def test_cspace_rejects_bad_input_for_n_joints():
    arm = PlanarArm([1.0, 1.0, 1.0])
    for bad in ((16, 16), (16, 16, 16, 16), 2, "fine"):
        with pytest.raises(rg.ParameterError, match="resolution"):
            arm.cspace([], resolution=bad)
    with pytest.raises(rg.GridError, match="goal"):
        arm.cspace([], (5.0, 5.0, 6.0, 6.0), resolution=8)
    with pytest.raises(rg.ProblemTooLargeError, match="c-space"):
        PlanarArm([1.0] * 8).cspace([], resolution=1024)


# -- kinematics ---------------------------------------------------------------------------


def test_forward_kinematics_of_one_and_two_links_against_closed_forms(rng):
    q1 = rng.uniform(-4, 4, (50, 1))
    arm = PlanarArm([0.7], base=(0.3, -0.5))
    want = np.stack([0.3 + 0.7 * np.cos(q1[:, 0]), -0.5 + 0.7 * np.sin(q1[:, 0])], -1)
    np.testing.assert_allclose(arm.tip(q1), want, atol=1e-15)
    np.testing.assert_allclose(arm.jacobian(q1)[:, :, 0], np.stack(
        [-0.7 * np.sin(q1[:, 0]), 0.7 * np.cos(q1[:, 0])], -1), atol=1e-15)
    q = rng.uniform(-4, 4, (50, 2))
    l1, l2 = 1.3, 0.45
    arm = PlanarArm([l1, l2], base=(-0.2, 0.4))
    t1, t12 = q[:, 0], q[:, 0] + q[:, 1]
    elbow = np.stack([-0.2 + l1 * np.cos(t1), 0.4 + l1 * np.sin(t1)], -1)
    tip = elbow + l2 * np.stack([np.cos(t12), np.sin(t12)], -1)
    p = arm.joints(q)
    assert p.shape == (50, 3, 2)
    np.testing.assert_allclose(p[:, 0], np.broadcast_to([-0.2, 0.4], (50, 2)), atol=0)
    np.testing.assert_allclose(p[:, 1], elbow, atol=1e-15)
    np.testing.assert_allclose(p[:, 2], tip, atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(arm.jacobian(q)), l1 * l2 * np.sin(q[:, 1]),
                               atol=1e-14)
    assert [len(x) for x in (arm.links(q[0]), arm.links(q))] == [3, 3]
    assert arm.reach == pytest.approx(l1 + l2) and arm.n_joints == 2


def test_forward_kinematics_broadcasts_over_leading_axes():
    arm = PlanarArm([1.0, 0.5, 0.25])
    q = np.zeros((3, 4, 3))
    assert arm.joints(q).shape == (3, 4, 4, 2)
    assert arm.tip(q).shape == (3, 4, 2)
    assert arm.jacobian(q).shape == (3, 4, 2, 3)
    assert arm.collides(q, [(1.0, -0.1, 2.0, 0.1)]).shape == (3, 4)
    assert arm.link_distances(q, [(5.0, 5.0, 6.0, 6.0)] * 2).shape == (3, 4, 3, 2)
    np.testing.assert_allclose(arm.tip(q), np.broadcast_to([1.75, 0.0], (3, 4, 2)))


def _point(arm, q, link, s):
    """The point at distance ``s`` along link ``link``, from the joint positions."""
    p = arm.joints(q)
    phi = np.cumsum(q)[link]
    return p[link] + s * np.array([np.cos(phi), np.sin(phi)])


@pytest.mark.parametrize("n", [3, 4])
def test_jacobians_match_central_differences(n, rng):
    for _ in range(8):
        arm = PlanarArm(rng.uniform(0.2, 1.5, n), base=tuple(rng.uniform(-1, 1, 2)))
        q = rng.uniform(-np.pi, np.pi, n)
        eps = 1e-6
        steps = eps * np.eye(n)
        num = np.stack([(arm.tip(q + e) - arm.tip(q - e)) / (2 * eps) for e in steps], 1)
        np.testing.assert_allclose(arm.jacobian(q), num, atol=1e-8)
        for link in range(n):
            s = rng.uniform(0, arm.lengths[link])
            num = np.stack([(_point(arm, q + e, link, s) - _point(arm, q - e, link, s))
                            / (2 * eps) for e in steps], 1)
            J = arm.point_jacobian(q, link=link, s=s)
            np.testing.assert_allclose(J, num, atol=1e-8)
            assert not np.any(J[:, link + 1:])  # later joints do not move the point


def test_contact_torque_of_n_links_is_virtual_work(rng):
    arm = PlanarArm([0.9, 0.7, 0.5, 0.4])
    q = rng.uniform(-np.pi, np.pi, 4)
    link, s = 2, 0.3
    point = _point(arm, q, link, s)
    f = np.array([0.4, -1.1])
    tau = contact_torque(arm, q, link=link, point=point, force=f)
    qdot = rng.normal(size=4)
    eps = 1e-6
    pdot = (_point(arm, q + eps * qdot, link, s) - _point(arm, q - eps * qdot, link, s)) / (2 * eps)
    assert tau.shape == (4,) and tau[3] == 0.0
    assert float(tau @ qdot) == pytest.approx(float(f @ pdot), abs=1e-8)
    with pytest.raises(rg.ParameterError, match="link"):
        contact_torque(arm, q, link=4, point=point, force=f)


_lengths = st.lists(st.floats(1e-3, 1e3), min_size=1, max_size=6)


@given(_lengths, st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
       st.data())
def test_the_tip_never_leaves_the_reach(lengths, base, data):
    n = len(lengths)
    q = np.array(data.draw(st.lists(st.floats(-20.0, 20.0), min_size=n, max_size=n)))
    arm = PlanarArm(lengths, base=base)
    # each link's step carries a few ulps (cos, sin, the product), each of the n sums
    # and the subtraction of the base one ulp of the partial sums, which are at most
    # |base| + sum(lengths); the angles' rounding only turns the links
    u = np.finfo(np.float64).eps
    tol = 8 * (n + 2) * u * (abs(base[0]) + abs(base[1]) + math.fsum(lengths))
    for qq in (q, np.zeros(n)):  # a drawn configuration and the stretched arm
        r = float(np.hypot(*(arm.tip(qq) - np.asarray(base))))
        assert r <= math.fsum(lengths) + tol
    assert arm.reach == math.fsum(lengths)


# -- inverse kinematics ----------------------------------------------------------------------


@given(lengths=st.lists(st.floats(0.05, 5.0), min_size=1, max_size=8),
       base=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
       where=st.floats(0.0, 1.0), angle=st.floats(-math.pi, math.pi))
@example(lengths=[1.0, 2.0], base=(0.0, 0.0), where=0.0, angle=1.15)  # folded: theta_2 = -pi
def test_inverse_kinematics_reaches_every_point_of_the_annulus(lengths, base, where, angle):
    """Targets anywhere between the inner and the outer rim (both rims included)
    of arms of 1-8 links: the tip lands within the tolerance."""
    arm = PlanarArm(lengths, base=base)
    r = arm.inner_reach + where * (arm.reach - arm.inner_reach)
    target = np.asarray(base) + r * np.array([math.cos(angle), math.sin(angle)])
    q = arm.inverse(target)
    assert q.shape == (arm.n_joints,) and np.all((-np.pi <= q) & (q < np.pi))
    # 1e-12 of the reach, and the rounding of a target placed on a rim
    assert np.hypot(*(arm.tip(q) - target)) <= 1e-12 * arm.reach + 1e-14 * (
        arm.reach + abs(base[0]) + abs(base[1]))


def test_inverse_kinematics_rims_and_redundancy(rng):
    arm = PlanarArm([1.0, 2.5, 0.5])
    assert arm.inner_reach == 1.0  # 2 * 2.5 - 4
    # on the outer rim the arm is stretched, on the inner one folded about its longest link
    np.testing.assert_allclose(arm.inverse((0.0, 4.0)), [np.pi / 2, 0.0, 0.0], atol=1e-15)
    q = arm.inverse((0.0, -1.0))
    np.testing.assert_allclose(np.cos(np.cumsum(q)), [0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(np.sin(np.cumsum(q)), [1.0, -1.0, 1.0], atol=1e-15)
    # three joints for a point: a family of answers, q0 picks the one nearby
    for _ in range(50):
        q_true = rng.uniform(-np.pi, np.pi, 3)
        target = arm.tip(q_true)
        if not arm.inner_reach + 1e-3 < np.hypot(*target) < arm.reach - 1e-3:
            continue
        near = arm.inverse(target, q0=q_true + rng.normal(0.0, 1e-3, 3))
        gap = np.abs(np.angle(np.exp(1j * (near - q_true))))
        assert gap.max() < 0.05
        np.testing.assert_allclose(arm.tip(near), target, atol=1e-11)


def test_inverse_kinematics_refuses_points_out_of_reach():
    arm = PlanarArm([1.0, 2.5, 0.5], base=(1.0, 0.0))
    with pytest.raises(rg.ParameterError, match=r"point must be within reach \(1 <= \|point - "
                                                r"base\| <= 4 m\); got \(5\.5, 0\) at 4\.5 m"):
        arm.inverse((5.5, 0.0))
    with pytest.raises(rg.ParameterError, match=r"within reach .* got \(1\.5, 0\) at 0\.5 m"):
        arm.inverse((1.5, 0.0))
    for bad in [(np.nan, 0.0), (1.0,), "xy", (1.0, 2.0, 3.0)]:
        with pytest.raises(rg.ParameterError, match="point must be a finite"):
            arm.inverse(bad)
    with pytest.raises(rg.ParameterError, match="q0 must be 3 finite angles"):
        arm.inverse((2.0, 1.0), q0=[0.0, np.inf, 0.0])
    with pytest.raises(rg.ParameterError, match=r"q must have shape \(\.\.\., 3\)"):
        arm.inverse((2.0, 1.0), q0=[0.0, 1.0])
    with pytest.raises(rg.ParameterError, match="maxiter"):
        arm.inverse((2.0, 1.0), maxiter=0)
    with pytest.raises(rg.ParameterError, match="tol"):
        arm.inverse((2.0, 1.0), tol=-1.0)
    with pytest.raises(rg.exceptions.SolverError, match="did not bring the tip within"):
        arm.inverse((2.0, 1.0), maxiter=1, tol=1e-15)


def test_two_link_inverse_picks_the_elbow_nearer_q0(rng):
    two = TwoLinkArm(0.7, 1.3, base=(0.2, -0.4))
    planar = PlanarArm([0.7, 1.3], base=(0.2, -0.4))
    for _ in range(40):
        q_true = rng.uniform(-np.pi, np.pi, 2)
        if abs(math.sin(q_true[1])) < 0.05:
            continue
        target = two.tip(q_true)
        for q in (two.inverse(target, q0=q_true + 0.01), planar.inverse(target, q0=q_true)):
            np.testing.assert_allclose(np.angle(np.exp(1j * (q - q_true))), 0.0, atol=1e-7)
        elbow = "up" if q_true[1] >= 0 else "down"
        np.testing.assert_allclose(two.inverse(target, elbow=elbow), q_true, atol=1e-9)


# -- the two-link arm is the two-joint planar arm ------------------------------------------


def test_two_link_arm_is_the_two_joint_planar_arm(rng):
    two = TwoLinkArm(0.7, 1.3, base=(0.2, -0.4))
    planar = PlanarArm([0.7, 1.3], base=(0.2, -0.4))
    assert isinstance(two, PlanarArm) and two.lengths == (0.7, 1.3) and two.n_joints == 2
    assert two.reach == planar.reach
    q = rng.uniform(-4, 4, (60, 2))
    np.testing.assert_array_equal(two.tip(q), planar.tip(q))
    np.testing.assert_array_equal(two.elbow(q), planar.joints(q)[:, 1])
    np.testing.assert_array_equal(two.jacobian(q), planar.jacobian(q))
    np.testing.assert_array_equal(two.point_jacobian(q, link=0, s=0.3),
                                  planar.point_jacobian(q, link=0, s=0.3))
    rects = [(0.5, 0.2, 1.0, 0.9), (-1.2, -1.0, -0.8, 0.1)]
    np.testing.assert_array_equal(two.collides(q, rects, margin=0.05),
                                  planar.collides(q, rects, margin=0.05))
    for res, margin in ((33, 0.0), ((40, 24), 0.05)):
        a = two.cspace(rects, (0.1, 1.2, 0.6, 1.5), resolution=res, margin=margin,
                       singular_sources=True)
        b = planar.cspace(rects, (0.1, 1.2, 0.6, 1.5), resolution=res, margin=margin,
                          singular_sources=True)
        np.testing.assert_array_equal(a.labels, b.labels)
        assert (a.spacing, a.origin, a.periodic) == (b.spacing, b.origin, b.periodic)
    # a dataclass still: equality, hashing, replacement
    import dataclasses

    assert two == TwoLinkArm(0.7, 1.3, base=(0.2, -0.4)) and two != planar
    assert hash(planar) == hash(PlanarArm((0.7, 1.3), base=[0.2, -0.4]))
    assert dataclasses.replace(two, l2=0.5).lengths == (0.7, 0.5)
    with pytest.raises(AttributeError):
        planar.lengths = (1.0,)


#: Digests of the paper problems' c-space labels (int8 bytes), as the two-link arm
#: built them before it became a planar arm.
_GOLDEN = {
    ("a", 40, 0.0): "3db9188b1ea93692", ("a", (36, 28), 0.05): "743bfb4122dee1be",
    ("b", 40, 0.0): "98ffadc1b389c60e", ("b", (36, 28), 0.05): "f98fbcb1a9b13e9b",
    ("chair", 40, 0.0): "807f6c3b32d6cafd", ("chair", (36, 28), 0.05): "2e1c938b63602c74",
}


@pytest.mark.parametrize("key", sorted(_GOLDEN, key=str))
def test_two_link_cspace_labels_are_unchanged(key):
    name, res, margin = key
    p = {"a": problem_a, "b": problem_b, "chair": problem_chair}[name]()
    labels = p.cspace(res, margin=margin).labels
    assert hashlib.sha256(labels.astype(np.int8).tobytes()).hexdigest()[:16] == _GOLDEN[key]


# -- validation -----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [[1.0, -0.5], [0.0], [1.0, np.nan], [np.inf], [], (),
                                 "long", 1.0, None, [1.0, "x"], [True, 1.0]])
def test_lengths_are_validated(bad):
    with pytest.raises(rg.ParameterError, match="lengths"):
        PlanarArm(bad)


def test_base_q_and_link_are_validated():
    with pytest.raises(rg.ParameterError, match="base"):
        PlanarArm([1.0], base=(0.0, np.nan))
    with pytest.raises(rg.ParameterError, match="base"):
        PlanarArm([1.0], base=(0.0, 1.0, 2.0))
    arm = PlanarArm([1.0, 1.0, 1.0])
    with pytest.raises(rg.ParameterError, match=r"q must have shape \(\.\.\., 3\)"):
        arm.tip([0.0, 0.0])
    for bad in (-1, 3, 1.0, True):
        with pytest.raises(rg.ParameterError, match="link"):
            arm.point_jacobian([0.0, 0.0, 0.0], link=bad, s=0.5)


# -- control of n joints --------------------------------------------------------------------

#: One box beside a three-link arm, the goal above it.
BOX = [(0.9, -0.5, 1.4, 0.2)]
GOAL = (0.6, 0.9, 1.1, 1.4)
ARM = PlanarArm([1.0, 0.8, 0.6])


@pytest.fixture(scope="module")
def field3():
    return rg.solve(ARM.cspace(BOX, GOAL, resolution=24))


def test_a_three_link_arm_reaches_the_goal_past_a_box(field3):
    rng = np.random.default_rng(3)
    starts = [s for s in rng.uniform(-np.pi, np.pi, (12, 3)) if not ARM.collides(s, BOX)]
    assert len(starts) >= 8
    h = 2 * np.pi / 24
    for start in starts:
        run = simulate(ARM, field3, start, obstacles=BOX, goals=[GOAL])
        assert run.status == "reached", (start, run.message)
        assert run.q.shape[1] == 3 and run.joints.shape == (len(run.t), 4, 2)
        assert not ARM.collides(run.q, BOX).any()  # never inside the box
        # it ends in a goal cell: the tip within half a cell's swing of the goal
        end = tuple(np.floor(rg.arm.angles_to_index(run.q[-1], 24) + 0.5).astype(int) % 24)
        assert field3.grid.labels[end] == rg.GOAL
        swing = 0.5 * h * sum(np.cumsum(ARM.lengths[::-1]))  # |d tip| <= sum_j |p_n - p_j| dq
        tx, ty = run.tip[-1]
        assert GOAL[0] - swing <= tx <= GOAL[2] + swing
        assert GOAL[1] - swing <= ty <= GOAL[3] + swing
        # and it went downhill: the potential at the end is below the start's
        phi = field3.phi
        c0 = tuple(np.floor(rg.arm.angles_to_index(run.q[0], 24) + 0.5).astype(int) % 24)
        assert phi[end] < phi[c0]


def test_three_link_equipotential_following_gets_round_an_unexpected_post(field3):
    start = (-2.5, 0.5, 0.3)
    post = [(0.0, 1.6, 0.3, 1.9)]
    run = simulate(ARM, field3, start, obstacles=BOX, unexpected=post)
    assert run.status == "reached", run.message
    assert run.contacts and all(not ev.expected for ev in run.contacts)
    for ev in run.contacts:
        assert ev.torque.shape == ev.v_follow.shape == ev.v_command.shape == (3,)
        # the torque projected onto the equipotential through the step's start: the
        # command is the descent -c grad phi there, so the projection is orthogonal
        # to it, and the torque differs from it by a multiple of it
        v, c, tau = ev.v_equipotential, ev.v_command, ev.torque
        np.testing.assert_allclose(v, equipotential_velocity(-c, tau), atol=1e-9)
        assert abs(v @ c) <= 1e-9 * np.linalg.norm(c) * np.linalg.norm(tau)
        r = tau - v
        off_line = abs(abs(r @ c) - np.linalg.norm(r) * np.linalg.norm(c))
        assert off_line <= 1e-9 * np.linalg.norm(tau) * np.linalg.norm(c)
    stopped = simulate(ARM, field3, start, obstacles=BOX, unexpected=post, mode="none")
    assert stopped.status == "stuck"


def test_three_link_map_update_turns_a_stall_into_arrival(field3):
    start = (-2.5, 0.5, 0.3)
    post = [(-0.6, 1.0, -0.3, 1.3)]
    run = simulate(ARM, field3, start, obstacles=BOX, unexpected=post)
    assert run.status == "stuck"
    up = map_update(field3, run, method="sor", compare=False)
    assert up.new_cells.shape[1] == 3 and len(up.new_cells) > 0
    again = simulate(ARM, up.field, start, obstacles=BOX, unexpected=post)
    assert again.status == "reached", again.message


def test_simulate_checks_the_cspace_against_the_arm(field3):
    two = rg.solve(TwoLinkArm().cspace([(1.5, -0.2, 2.5, 0.2)], (0.5, 0.5, 0.9, 0.9),
                                       resolution=16))
    with pytest.raises(rg.GridError, match="3-D periodic"):
        simulate(ARM, two, (0.0, 0.0, 0.0))
    with pytest.raises(rg.ParameterError, match="start"):
        simulate(ARM, field3, (0.0, 0.0))
    with pytest.raises(rg.GridError, match="periodic"):
        simulate(TwoLinkArm(), field3, (0.0, 1.0))


def test_a_three_link_contact_is_drawn_in_a_plane_of_the_gradient(field3, tmp_path):
    from resistgrid.paths import sample_gradient
    from resistgrid.plotting import contact_plane, offscreen, plot_contact, save_figure

    post = [(0.0, 1.6, 0.3, 1.9)]
    run = simulate(ARM, field3, (-2.5, 0.5, 0.3), obstacles=BOX, unexpected=post)
    ev = run.contacts[0]
    grad = sample_gradient(field3, rg.arm.angles_to_index(ev.q, 24))
    basis = contact_plane(grad, ev.v_command, ev.torque)
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(basis[1], grad / np.linalg.norm(grad))
    # the streamline command lies in the plane whole; the legend gives the others' shares
    c = ev.v_command / np.linalg.norm(ev.v_command)
    assert np.linalg.norm(basis @ c) == pytest.approx(1.0, abs=1e-12)
    assert basis[0] @ ev.v_command >= 0  # the first axis points along the command's slide
    torque_share = np.linalg.norm(basis @ ev.torque) / np.linalg.norm(ev.torque)
    # with nothing off the gradient, a unit axis gives the plane
    t = contact_plane(grad, grad, 2 * grad)[0]
    assert t @ grad == pytest.approx(0.0, abs=1e-12) and np.linalg.norm(t) == pytest.approx(1)
    with offscreen():
        ax = plot_contact(ev, grad, arm=ARM, obstacle=post[0])
        assert "3 joints" in ax[1].get_title()
        assert "equipotential" in ax[1].get_xlabel()
        labels = ax[1].get_legend_handles_labels()[1]
        assert any(lab.endswith(", 100 % in the plane") for lab in labels
                   if lab.startswith(r"$v_\psi$"))
        assert any(lab.endswith(f", {100 * torque_share:.0f} % in the plane") for lab in labels
                   if lab.startswith("$f$"))
        save_figure(ax[0], tmp_path / "contact3.png")
        cut = {k: getattr(ev, k)[:2] for k in ("q", "torque", "v_command", "v_equipotential",
                                               "v_follow")}
        two = plot_contact(dataclasses.replace(ev, **cut), grad[:2])  # two joints: theta axes
        assert two[1].get_xlabel().startswith(r"$\dot\theta_1$")
    assert (tmp_path / "contact3.png").stat().st_size > 10_000
