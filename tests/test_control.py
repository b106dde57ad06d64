"""Harmonic velocity control: control laws, contact torques, simulated runs, map updates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import resistgrid as rg
from resistgrid.arm import TwoLinkArm, angles_to_index, problem_a, problem_b
from resistgrid.control import (
    ContactEvent,
    admittance_velocity,
    contact_torque,
    equipotential_velocity,
    map_update,
    resolve_field,
    simulate,
    streamline_velocity,
    update_map,
)

vec = st.integers(2, 5).flatmap(
    lambda n: st.tuples(arrays(np.float64, n, elements=st.floats(-10, 10)),
                        arrays(np.float64, n, elements=st.floats(-10, 10))))


# -- control laws ------------------------------------------------------------------------


@given(vec)
@example((np.array([1.63943149e-161, 0.0]), np.array([1.0, 1.0])))  # g . g subnormal
@example((np.array([7.69785816e-202, 7.69785816e-202]), np.array([1.0, 1.0])))  # g . g = 0
def test_equipotential_velocity_is_orthogonal_to_the_gradient(pair):
    g, f = pair
    v = equipotential_velocity(g, f)
    if not np.any(g):
        np.testing.assert_array_equal(v, f)  # every direction is equipotential
        return
    g = g / np.abs(g).max()  # its direction (a gradient of 1e-200 is one, g . g underflows)
    gn = np.linalg.norm(g)
    assert abs(np.dot(v, g)) <= 1e-12 * gn * max(np.linalg.norm(f), 1.0)
    # it is the projection of f: f - v is parallel to g, and v is not longer than f
    r = f - v
    assert abs(np.linalg.norm(r) * gn - abs(np.dot(r, g))) <= 1e-9 * (1 + np.linalg.norm(f)) * gn
    assert np.linalg.norm(v) <= np.linalg.norm(f) * (1 + 1e-12) + 1e-300


@given(arrays(np.float64, 3, elements=st.floats(-5, 5)),
       arrays(np.float64, 3, elements=st.floats(-5, 5)), st.floats(0.1, 3.0))
def test_equipotential_velocity_is_the_papers_cross_product_in_3d(g, f, c):
    v_psi = c * g
    paper = np.cross(v_psi, np.cross(f, v_psi))  # v_phi = v_psi x (f x v_psi)
    ours = np.dot(v_psi, v_psi) * equipotential_velocity(g, f) if np.any(g) else paper
    np.testing.assert_allclose(ours, paper, atol=1e-9 * (1 + np.abs(paper).max()))


def test_equipotential_velocity_speed_and_singular_case():
    v = equipotential_velocity([0.0, 2.0], [3.0, 5.0], speed=0.5)
    np.testing.assert_allclose(v, [0.5, 0.0])
    # a force along the gradient has no equipotential part: the paper's singular case
    np.testing.assert_allclose(equipotential_velocity([1.0, 1.0], [-2.0, -2.0], speed=1.0), 0.0)


def test_streamline_velocity_is_speed_limited_descent():
    g = np.array([[3.0, 4.0], [0.03, 0.04], [0.0, 0.0]])
    v = streamline_velocity(g, speed=2.0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), [2.0, 2.0, 0.0])
    np.testing.assert_allclose(v[0] / 2.0, -g[0] / 5.0)
    v = streamline_velocity(g, speed=2.0, gain=10.0)  # v = -c grad, unless faster than 2
    np.testing.assert_allclose(v[1], -10.0 * g[1])
    np.testing.assert_allclose(np.linalg.norm(v[0]), 2.0)


def test_tiny_and_huge_gradients_keep_their_direction():
    # |g|^2 underflows below 1e-154 and overflows above 1e154; the direction does not
    g = np.array([[1e-200, 1e-200], [3e-170, 4e-170], [3e160, 4e160], [5e-324, 0.0]])
    v = streamline_velocity(g, speed=2.0)
    np.testing.assert_allclose(v, [[-np.sqrt(2), -np.sqrt(2)], [-1.2, -1.6], [-1.2, -1.6],
                                   [-2.0, 0.0]], rtol=1e-15)
    # with a gain the command is -c grad: it underflows like grad itself
    np.testing.assert_allclose(streamline_velocity(g[1], speed=2.0, gain=1e10),
                               -1e10 * g[1], rtol=1e-15)
    e = equipotential_velocity(g[:3], [[1.0, 0.0], [0.0, 1.0], [4.0, -3.0]])
    np.testing.assert_allclose(e, [[0.5, -0.5], [-0.48, 0.36], [4.0, -3.0]], rtol=1e-15,
                               atol=1e-15)


def test_admittance_velocity():
    np.testing.assert_allclose(admittance_velocity([1.0, 0.0], [2.0, 4.0], 0.5), [2.0, 2.0])
    A = np.array([[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(admittance_velocity([0.0, 0.0], [1.0, 2.0], A), [2.0, 1.0])
    with pytest.raises(rg.ParameterError, match="admittance"):
        admittance_velocity([0.0, 0.0], [1.0, 2.0], np.eye(3))


@given(st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(0.05, 1.0),
       st.sampled_from([0, 1]), st.floats(-3, 3), st.floats(-3, 3))
def test_contact_torque_obeys_virtual_work(t1, t2, frac, link, fx, fy):
    """tau . qdot = f . pdot for the material point of the link at the contact."""
    arm = TwoLinkArm(1.0, 0.7)
    q = np.array([t1, t2])
    s = frac * (arm.l1 if link == 0 else arm.l2)

    def point(qq):
        if link == 0:
            return s * np.array([np.cos(qq[0]), np.sin(qq[0])])
        return arm.elbow(qq) + s * np.array([np.cos(qq[0] + qq[1]), np.sin(qq[0] + qq[1])])

    f = np.array([fx, fy])
    tau = contact_torque(arm, q, link=link, point=point(q), force=f)
    for qdot in np.eye(2):
        eps = 1e-6
        pdot = (point(q + eps * qdot) - point(q - eps * qdot)) / (2 * eps)
        assert np.dot(tau, qdot) == pytest.approx(np.dot(f, pdot), abs=1e-7)


# -- simulated runs ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def problem_a_field():
    p = problem_a()
    return p, rg.solve(p.cspace(96), k=0.98, method="direct")


def _collision_free(arm, q, rects):
    return not arm.collides(np.asarray(q), np.asarray(rects)).any()


def test_control_reaches_goal_without_unexpected_obstacles(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles, goals=p.goals)
    assert run.status == "reached"
    assert run.contacts == []
    assert f.grid.labels[tuple(np.floor(angles_to_index(run.q[-1], 96) + 0.5).astype(int)
                               % 96)] == rg.GOAL
    # the joint speed limit holds on every step
    steps = np.linalg.norm((np.diff(run.q, axis=0) + np.pi) % (2 * np.pi) - np.pi, axis=1)
    assert steps.max() <= 0.6 * 0.04 * (1 + 1e-9)


def test_control_reaches_goal_round_an_unexpected_obstacle(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected, goals=p.goals)
    assert run.status == "reached", run.message
    assert len(run.contacts) > 0
    assert all(not ev.expected for ev in run.contacts)  # it met the unmapped post
    # the arm never passes through anything, mapped or not
    assert _collision_free(p.arm, run.q, p.all_obstacles)
    # the field was not recomputed: the free run's streamline goes through the post
    free = simulate(p.arm, f, p.control_start, goals=p.goals)
    assert p.arm.collides(free.q, p.unexpected).any()
    # every contact: the sensed force points out of the obstacle, the reaction is
    # orthogonal to the gradient up to the small separating part
    for ev in run.contacts:
        assert isinstance(ev, ContactEvent)
        assert np.dot(ev.force, ev.normal) > 0
        np.testing.assert_allclose(np.linalg.norm(ev.normal), 1.0)
        tau = contact_torque(p.arm, ev.q, link=ev.link, point=ev.point, force=ev.force)
        np.testing.assert_allclose(ev.torque, tau, rtol=1e-9, atol=1e-9)
        # the recorded equipotential velocity is the torque less its part along the
        # blocked command (which is along the step's gradient): P tau
        v_eq, cmd = ev.v_equipotential, ev.v_command
        scale = np.linalg.norm(tau) * np.linalg.norm(cmd)
        assert abs(np.dot(v_eq, cmd)) <= 1e-12 * scale
        rest = tau - v_eq
        assert abs(rest[0] * cmd[1] - rest[1] * cmd[0]) <= 1e-12 * scale


def test_control_without_a_reaction_gets_stuck(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected, mode="none", stall_time=1.0)
    assert run.status == "stuck"
    assert run.in_contact[-1]
    assert _collision_free(p.arm, run.q, p.all_obstacles)


def test_admittance_control_reacts_to_contact_and_never_penetrates(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected, mode="admittance", admittance=0.02, t_max=20.0)
    assert run.status in ("reached", "stuck")
    assert len(run.contacts) > 0
    assert _collision_free(p.arm, run.q, p.all_obstacles)
    for ev in run.contacts:  # V = V0 + A tau, speed-limited
        v = ev.v_command + 0.02 * ev.torque
        v = v * min(1.0, 0.6 / np.linalg.norm(v))
        np.testing.assert_allclose(ev.v_follow, v, atol=1e-12)


@pytest.mark.parametrize("k", [0.98, 0.0])
def test_problem_b_no_path_starts_are_reported(k):
    p = problem_b()
    f = rg.solve(p.cspace(64), k=k, method="direct")
    for s in p.no_path_starts:
        run = simulate(p.arm, f, s, obstacles=p.obstacles)
        assert run.status == "no_path", run.message
        assert len(run.t) == 1  # it did not move
        path = rg.streamline(f, angles_to_index(s, 64))
        assert path.status == "no_path"
    for s in p.starts:
        assert simulate(p.arm, f, s, obstacles=p.obstacles).status == "reached"


def test_simulate_rejects_bad_input(problem_a_field):
    p, f = problem_a_field
    with pytest.raises(rg.GridError, match="collides"):
        simulate(p.arm, f, (0.0, 0.0), obstacles=p.obstacles)  # stretched into the box
    with pytest.raises(rg.GridError, match="mode"):
        simulate(p.arm, f, p.control_start, mode="push")
    for name, bad in (("speed", -1.0), ("dt", 0.0), ("t_max", np.inf), ("gain", "high"),
                      ("stiffness", np.nan), ("stall_time", None), ("release", -0.1),
                      ("friction", -0.3)):
        with pytest.raises(rg.ParameterError, match=name):
            simulate(p.arm, f, p.control_start, **{name: bad})
    with pytest.raises(rg.ParameterError, match="start"):
        simulate(p.arm, f, (np.nan, 0.0))
    flat = rg.solve(rg.gallery.room(8), method="direct")
    with pytest.raises(rg.GridError, match="periodic"):
        simulate(p.arm, flat, (0.0, 0.0))


# -- map updates and the incremental re-solve ----------------------------------------------


def test_map_update_marks_free_cells_beyond_the_contacts(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected)
    grid, cells = update_map(f.grid, run)
    assert len(cells) > 0
    assert np.all(f.grid.labels[tuple(cells.T)] == rg.FREE)
    assert np.all(grid.labels[tuple(cells.T)] == rg.OBSTACLE)
    assert (grid.labels != f.grid.labels).sum() == len(cells)
    # each new cell is next to a configuration where the arm touched the post
    qc = np.array([ev.q for ev in run.contacts])
    ic = angles_to_index(qc, 96)
    d = np.abs((cells[:, None, :] - ic[None, :, :] + 48) % 96 - 48).max(axis=2).min(axis=1)
    assert d.max() <= 1.5
    for bad in (0, 1.5, True):
        with pytest.raises(rg.ParameterError, match="min_contacts"):
            update_map(f.grid, run, min_contacts=bad)


@pytest.mark.parametrize("method", ["sor", "amg"])
def test_incremental_resolve_equals_a_cold_solve(method, rng):
    p = problem_b()
    grid = p.cspace(48)
    prev = rg.solve(grid, k=0.98, method=method)
    free = np.argwhere(grid.labels == rg.FREE)
    new = free[rng.choice(len(free), 12, replace=False)]
    mask = np.zeros(grid.shape, bool)
    mask[tuple(new.T)] = True
    up = resolve_field(prev, grid.with_obstacles(mask), method=method, new_cells=new)
    assert up.max_difference <= 1e-8
    direct = rg.solve(up.grid, k=0.98, method="direct")
    np.testing.assert_allclose(up.field.phi, direct.phi, atol=1e-8)
    np.testing.assert_allclose(up.cold_field.phi, direct.phi, atol=1e-8)
    assert up.field.k == 0.98
    assert up.warm_iterations <= up.cold_iterations
    assert len(up.new_cells) == 12


def test_map_update_after_a_run_resolves_and_helps(problem_a_field):
    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected)
    up = map_update(f, run, method="amg")
    direct = rg.solve(up.grid, k=0.98, method="direct")
    np.testing.assert_allclose(up.field.phi, direct.phi, atol=1e-8)
    again = simulate(p.arm, up.field, p.control_start, obstacles=p.obstacles,
                     unexpected=p.unexpected)
    assert again.status == "reached"
    assert len(again.contacts) <= len(run.contacts)


def test_resolve_field_rejects_a_different_shape_or_method():
    p = problem_b()
    prev = rg.solve(p.cspace(32), k=0.5, method="direct")
    with pytest.raises(rg.GridError, match="shape"):
        resolve_field(prev, p.cspace(40))
    with pytest.raises(rg.GridError, match="method"):
        resolve_field(prev, p.cspace(32), method="direct")


def test_trajectory_and_update_plots(problem_a_field, tmp_path):
    from resistgrid.plotting import save_figure

    p, f = problem_a_field
    run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
                   unexpected=p.unexpected, goals=p.goals)
    axes = run.plot()
    assert len(axes) == 2
    assert axes[0].get_xlabel() == "x (m)" and "theta_1" in axes[1].get_xlabel()
    save_figure(axes[0], tmp_path / "run.png")
    up = map_update(f, run)
    axes = up.plot(arm=p.arm, obstacles=p.obstacles, unexpected=p.unexpected)
    save_figure(axes[0], tmp_path / "update.png")
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert (tmp_path / "update.png").stat().st_size > 10_000
    assert "reached" in repr(run)
