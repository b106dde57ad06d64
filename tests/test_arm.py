"""The two-link arm: kinematics, exact geometry, configuration space, gallery problems."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.ndimage import label as nd_label

import resistgrid as rg
from resistgrid.arm import (
    TwoLinkArm,
    angles_to_index,
    index_to_angles,
    point_rect_distance,
    problem_a,
    problem_b,
    problem_chair,
    segment_hits_rect_scalar,
    segment_rect_closest,
    segment_rect_distance,
    segments_hit_rects,
    wrap_angle,
)

# -- kinematics ---------------------------------------------------------------


def test_forward_kinematics_analytic_values():
    arm = TwoLinkArm()
    e, t = arm.forward([0.0, 0.0])
    np.testing.assert_allclose(e, [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(t, [2.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(arm.tip([np.pi / 2, -np.pi / 2]), [1.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(arm.tip([np.pi, np.pi]), [0.0, 0.0], atol=1e-15)  # folded
    # unequal links, offset base: elbow at 60 deg, link 2 pointing straight up
    arm = TwoLinkArm(0.7, 0.4, base=(0.5, -0.2))
    e, t = arm.forward([np.pi / 3, np.pi / 6])
    np.testing.assert_allclose(e, [0.5 + 0.35, -0.2 + 0.7 * np.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(t, e + [0.0, 0.4], atol=1e-15)
    assert arm.reach == pytest.approx(1.1)


def test_forward_kinematics_broadcasts():
    arm = TwoLinkArm(1.0, 0.5)
    q = np.zeros((3, 4, 2))
    assert arm.tip(q).shape == (3, 4, 2)
    assert arm.jacobian(q).shape == (3, 4, 2, 2)


@given(st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(0.2, 2.0),
       st.floats(0.2, 2.0))
def test_jacobian_matches_finite_differences_and_determinant(t1, t2, l1, l2):
    arm = TwoLinkArm(l1, l2, base=(0.3, -0.1))
    q = np.array([t1, t2])
    J = arm.jacobian(q)
    eps = 1e-6
    num = np.stack([(arm.tip(q + eps * e) - arm.tip(q - eps * e)) / (2 * eps)
                    for e in np.eye(2)], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-8)
    assert np.linalg.det(J) == pytest.approx(l1 * l2 * np.sin(t2), abs=1e-12)


@given(st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(0.0, 1.0),
       st.sampled_from([0, 1]))
def test_point_jacobian_matches_finite_differences(t1, t2, frac, link):
    arm = TwoLinkArm(0.8, 1.3)
    s = frac * (arm.l1 if link == 0 else arm.l2)

    def point(q):
        if link == 0:
            return np.asarray(arm.base) + s * np.array([np.cos(q[0]), np.sin(q[0])])
        return arm.elbow(q) + s * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])

    q = np.array([t1, t2])
    eps = 1e-6
    num = np.stack([(point(q + eps * e) - point(q - eps * e)) / (2 * eps) for e in np.eye(2)],
                   axis=1)
    np.testing.assert_allclose(arm.point_jacobian(q, link=link, s=s), num, atol=1e-8)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_inverse_kinematics_round_trip(elbow, rng):
    arm = TwoLinkArm(1.0, 0.8, base=(0.1, 0.2))
    for _ in range(20):
        r = rng.uniform(0.3, 1.75)
        a = rng.uniform(-np.pi, np.pi)
        p = np.asarray(arm.base) + r * np.array([np.cos(a), np.sin(a)])
        q = arm.inverse(p, elbow=elbow)
        np.testing.assert_allclose(arm.tip(q), p, atol=1e-12)
        assert (q[1] >= 0) if elbow == "up" else (q[1] <= 0)
    with pytest.raises(rg.ParameterError, match="within reach"):
        arm.inverse((5.0, 0.0))
    with pytest.raises(rg.GridError, match="elbow"):
        arm.inverse((1.0, 0.0), elbow="left")


def test_arm_rejects_bad_lengths():
    with pytest.raises(rg.ParameterError, match="l1"):
        TwoLinkArm(0.0, 1.0)
    with pytest.raises(rg.ParameterError, match="l2"):
        TwoLinkArm(1.0, "long")
    with pytest.raises(rg.ParameterError, match="base"):
        TwoLinkArm(1.0, 1.0, base=(0.0, np.nan))
    with pytest.raises(rg.ParameterError, match=r"q must have shape \(\.\.\., 2\)"):
        TwoLinkArm().tip([0.0, 0.0, 0.0])


def test_angles_and_cells_are_inverse_and_wrap():
    n = 16
    idx = np.arange(n, dtype=float)
    q = index_to_angles(idx, n)
    np.testing.assert_allclose(q, -np.pi + (idx + 0.5) * 2 * np.pi / n)
    np.testing.assert_allclose(angles_to_index(q, n), idx, atol=1e-12)
    # a full turn maps to the same index
    np.testing.assert_allclose(angles_to_index(q + 2 * np.pi, n), idx, atol=1e-9)
    assert np.all((wrap_angle(np.linspace(-10, 10, 101)) >= -np.pi)
                  & (wrap_angle(np.linspace(-10, 10, 101)) < np.pi))


@given(st.floats(-1e6, 1e6))
@example(float(np.nextafter(-np.pi, -4.0)))  # (t + pi) % 2 pi rounded up to 2 pi itself
@example(float(-3 * np.pi))
def test_wrap_angle_stays_in_the_half_open_turn(t):
    w = float(wrap_angle(t))
    assert -np.pi <= w < np.pi
    assert abs(np.sin(w) - np.sin(t)) < 1e-9 * max(1.0, abs(t)) and \
        abs(np.cos(w) - np.cos(t)) < 1e-9 * max(1.0, abs(t))


# -- exact geometry against sampling ---------------------------------------------------

# workspace coordinates in metres, resolved to a nanometre: geometry at subnormal
# scales (a gap of 1e-183 m) would only test floating-point underflow
coords = st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: round(v, 9))


def _sample_segment(p0, p1, k):
    t = np.linspace(0.0, 1.0, k)[:, None]
    return np.asarray(p0)[None, :] * (1 - t) + np.asarray(p1)[None, :] * t


def _inside(pts, r, pad=0.0):
    return ((pts[:, 0] >= r[0] - pad) & (pts[:, 0] <= r[2] + pad)
            & (pts[:, 1] >= r[1] - pad) & (pts[:, 1] <= r[3] + pad))


sizes = st.floats(0.0, 1.5).map(lambda v: round(v, 9))


@given(coords, coords, coords, coords, coords, coords, sizes, sizes)
def test_segment_rect_intersection_brackets_sampling(x0, y0, x1, y1, rx, ry, w, h):
    rect = (rx, ry, rx + w, ry + h)
    k = 2001
    pts = _sample_segment((x0, y0), (x1, y1), k)
    step = np.hypot(x1 - x0, y1 - y0) / (k - 1)
    exact = bool(segments_hit_rects([x0, y0], [x1, y1], [rect])[0])
    assert exact == segment_hits_rect_scalar(x0, y0, x1, y1, rect)
    if _inside(pts, rect).any():
        assert exact  # a sampled point inside means the segment meets the box
    if exact:
        assert _inside(pts, rect, pad=step).any()  # ... and within one step of a sample
    d = segment_rect_distance([x0, y0], [x1, y1], [rect])[0]
    sampled = point_rect_distance(pts, [rect])[:, 0].min()
    assert d <= sampled + 1e-12
    assert d >= sampled - step - 1e-12
    assert (d == 0) == exact


def test_segment_rect_closest_points():
    # a vertical segment left of a box: the closest pair is horizontal, at the box's edge
    dist, t, on_seg, on_box = segment_rect_closest([0.0, -1.0], [0.0, 1.0], [(1.0, 0.2, 2.0, 3.0)])
    assert dist[0] == pytest.approx(1.0)
    np.testing.assert_allclose(on_box[0] - on_seg[0], [1.0, 0.0])  # (the pair is not unique)
    assert on_seg[0][0] == 0.0 and 0.2 <= on_seg[0][1] <= 1.0
    assert t[0] == pytest.approx((on_seg[0][1] + 1.0) / 2.0)
    # a corner closest to the segment's interior
    dist, t, on_seg, on_box = segment_rect_closest([0.0, 0.0], [2.0, 2.0], [(1.5, 0.0, 3.0, 0.5)])
    np.testing.assert_allclose(on_box[0], [1.5, 0.5])
    assert dist[0] == pytest.approx(np.sqrt(2) / 2)
    np.testing.assert_allclose(on_seg[0], [1.0, 1.0])


# -- configuration space against brute-force sampling of the links ---------------------


def _sampled_cspace(arm, obstacles, n, k=300, pad=0.0, margin=0.0):
    """Slow reference: is any of k points along either link inside a (padded) box?"""
    out = np.zeros((n, n), dtype=bool)
    th = -np.pi + (np.arange(n) + 0.5) * 2 * np.pi / n
    t = np.linspace(0.0, 1.0, k)
    for i, t1 in enumerate(th):
        for j, t2 in enumerate(th):
            b, e, tip = arm.links(np.array([t1, t2]))
            pts = np.concatenate([b + t[:, None] * (e - b), e + t[:, None] * (tip - e)])
            for r in obstacles:
                if margin > 0:
                    hit = point_rect_distance(pts, [r])[:, 0].min() <= margin + pad
                else:
                    hit = _inside(pts, r, pad).any()
                if hit:
                    out[i, j] = True
                    break
    return out


@pytest.mark.parametrize("problem", [problem_a, problem_b, problem_chair])
def test_cspace_obstacles_match_brute_force_sampling(problem):
    p = problem()
    n, k = 40, 300
    grid = p.arm.cspace(p.obstacles, p.goals, resolution=n)
    obs = grid.labels == rg.OBSTACLE
    step = max(p.arm.l1, p.arm.l2) / (k - 1)
    inner = _sampled_cspace(p.arm, p.obstacles, n, k)
    outer = _sampled_cspace(p.arm, p.obstacles, n, k, pad=step)
    assert np.all(obs[inner])           # every sampled collision is an obstacle cell
    assert not np.any(obs & ~outer)     # every obstacle cell has a sample within one step
    assert (outer & ~inner).sum() <= 0.02 * n * n  # the bracket is tight
    assert grid.periodic == (True, True)
    np.testing.assert_allclose(grid.spacing, (2 * np.pi / n,) * 2)


def test_cspace_margin_matches_sampled_distance():
    p = problem_b()
    n, k, m = 32, 300, 0.1
    grid = p.arm.cspace(p.obstacles, p.goals, resolution=n, margin=m)
    plain = p.arm.cspace(p.obstacles, p.goals, resolution=n)
    obs = grid.labels == rg.OBSTACLE
    assert np.all(obs[plain.labels == rg.OBSTACLE])
    assert obs.sum() > (plain.labels == rg.OBSTACLE).sum()
    step = max(p.arm.l1, p.arm.l2) / (k - 1)
    inner = _sampled_cspace(p.arm, p.obstacles, n, k, margin=m)
    outer = _sampled_cspace(p.arm, p.obstacles, n, k, margin=m, pad=step)
    assert np.all(obs[inner])
    assert not np.any(obs & ~outer)


def test_cspace_goals_and_singular_sources():
    p = problem_a()
    n = 64
    grid = p.arm.cspace(p.obstacles, p.goals, resolution=n, singular_sources=True)
    q = p.arm.configurations(n)
    tip_in = p.arm.tip_in(q, p.goals)
    hit = p.arm.collides(q, p.obstacles)
    goals = grid.labels == rg.GOAL
    assert np.array_equal(goals, tip_in & ~hit)
    src = grid.labels == rg.SOURCE
    # the cells straddling theta2 = 0 and theta2 = -pi, wherever they are not obstacles
    cols = {int(c) for c in np.argwhere(src)[:, 1]}
    assert cols == {0, n // 2}
    assert np.array_equal(src[:, [0, n // 2]], ~hit[:, [0, n // 2]] & ~goals[:, [0, n // 2]])
    # their centres are the configurations nearest to sin(theta2) = 0, half a cell away
    th2 = index_to_angles(np.array([0.0, n / 2]), n)
    np.testing.assert_allclose(np.abs(np.sin(th2)), np.sin(np.pi / n), atol=1e-12)


def test_cspace_rejects_bad_input():
    arm = TwoLinkArm()
    with pytest.raises(rg.ParameterError, match="obstacles"):
        arm.cspace([(1.0, 1.0, 0.0, 2.0)], (0.5, 0.5, 0.6, 0.6), resolution=16)
    for bad in (3, 16.5, True, "many", (16, 16, 16)):
        with pytest.raises(rg.ParameterError, match="resolution"):
            arm.cspace([], (0.5, 0.5, 0.6, 0.6), resolution=bad)
    with pytest.raises(rg.GridError, match="goal"):
        arm.cspace([], (5.0, 5.0, 6.0, 6.0), resolution=16)  # out of reach
    for bad in (-1, np.inf, "wide"):
        with pytest.raises(rg.ParameterError, match="margin"):
            arm.cspace([], (0.3, 0.3, 1.0, 1.0), resolution=16, margin=bad)


# -- gallery problems ------------------------------------------------------------------


def _goal_components(grid):
    """Independent connectivity: 4-connected components of free+goal cells on the torus."""
    ok = (grid.labels == rg.FREE) | (grid.labels == rg.GOAL)
    lab, _ = nd_label(ok)
    # merge labels across the periodic seams
    parent = {i: i for i in range(lab.max() + 1)}

    def find(a):
        while parent[a] != a:
            a = parent[a]
        return a

    for a, b in list(zip(lab[0, :], lab[-1, :])) + list(zip(lab[:, 0], lab[:, -1])):
        if a and b:
            parent[find(a)] = find(b)
    roots = np.vectorize(find)(lab)
    with_goal = set(np.unique(roots[grid.labels == rg.GOAL]).tolist())
    return roots, with_goal


@pytest.mark.parametrize("problem", [problem_a, lambda: problem_a(two_goals=True),
                                     problem_b, problem_chair])
def test_gallery_starts_have_paths_and_no_path_starts_do_not(problem):
    p = problem()
    grid = p.cspace(96)
    roots, with_goal = _goal_components(grid)
    for s in p.starts + ((p.control_start,) if p.control_start else ()):
        c = tuple(np.floor(angles_to_index(s, grid.shape) + 0.5).astype(int) % 96)
        assert grid.labels[c] == rg.FREE
        assert roots[c] in with_goal
        assert not p.arm.collides(np.asarray(s), p.obstacles)
    for s in p.no_path_starts:
        c = tuple(np.floor(angles_to_index(s, grid.shape) + 0.5).astype(int) % 96)
        assert grid.labels[c] == rg.FREE
        assert roots[c] not in with_goal


def test_problem_b_has_no_path_starts_and_two_goals():
    p = problem_b()
    assert len(p.goals) == 2 and len(p.obstacles) == 2 and len(p.no_path_starts) >= 2


# -- paths on the torus -----------------------------------------------------------------


def test_streamline_crosses_theta_pi_through_the_wrap():
    """A post near the base blocks link 1 around theta1 = 0 for every theta2, so the
    only way from theta1 = -0.8 to a goal at theta1 ~ +0.9 is round through +-pi."""
    arm = TwoLinkArm()
    post = (0.3, -0.08, 0.7, 0.08)
    goal = (0.7, 1.2, 1.0, 1.5)
    n = 64
    grid = arm.cspace([post], goal, resolution=n, singular_sources=True)
    blocked = grid.labels[:, 1:n // 2] == rg.OBSTACLE
    wall_rows = np.flatnonzero(blocked.all(axis=1))
    assert len(wall_rows) > 0 and np.all(np.abs(index_to_angles(wall_rows, n)) < 0.4)
    f = rg.solve(grid, k=0.98, method="direct")
    start = (-0.8, 1.0)
    path = rg.streamline(f, angles_to_index(start, n))
    assert path.status == "reached"
    q = index_to_angles(path.points, n)
    t1 = q[:, 0]
    jumps = np.abs(np.diff(t1)) > np.pi
    assert jumps.any()                                  # it crossed theta1 = +-pi
    assert not np.any(np.abs(t1) < 0.25)                # never through the wall
    assert grid.labels[path.goal] == rg.GOAL
    unwrapped = np.unwrap(t1)
    assert unwrapped[-1] - unwrapped[0] < -np.pi        # it went the long way round


def test_draw_arm_takes_color_and_its_british_alias():
    from resistgrid.plotting import draw_arm, new_axes, offscreen

    with offscreen():
        ax = new_axes()
        draw_arm(ax, TwoLinkArm(), [0.0, 0.0], color="red", joints=False)
        draw_arm(ax, TwoLinkArm(), [0.0, 0.0], colour="blue", joints=False)
    assert [line.get_color() for line in ax.lines] == ["red", "blue"]
