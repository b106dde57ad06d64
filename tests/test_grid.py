"""Grid: labels, periodic axes, spacing, conductances, editing and validation."""

import numpy as np
import pytest

import resistgrid as rg
from resistgrid.exceptions import GridError, ResistGridError


def test_label_constants():
    assert (rg.FREE, rg.OBSTACLE, rg.GOAL, rg.SOURCE) == (0, 1, 2, 3)


@pytest.mark.parametrize("shape", [(5,), (3, 4), (2, 3, 4), (2, 2, 2, 3)])
def test_shapes_and_defaults(shape):
    g = rg.Grid(np.zeros(shape, dtype=int))
    assert g.shape == shape and g.ndim == len(shape)
    assert g.periodic == (False,) * len(shape)
    assert g.spacing == (1.0,) * len(shape)
    assert g.labels.dtype == np.int8
    assert not g.labels.flags.writeable


def test_periodic_per_axis_and_scalar():
    g = rg.Grid(np.zeros((3, 4)), periodic=(True, False))
    assert g.periodic == (True, False)
    assert rg.Grid(np.zeros((3, 4)), periodic=True).periodic == (True, True)
    with pytest.raises(GridError, match="periodic"):
        rg.Grid(np.zeros((3, 4)), periodic=(True, False, True))


def test_with_goals_returns_new_grid_and_rejects_obstacles():
    labels = np.zeros((3, 3), dtype=int)
    labels[0, 0] = rg.OBSTACLE
    g = rg.Grid(labels)
    g2 = g.with_goals([(1, 1), (2, 2)])
    assert g2 is not g
    assert (g.labels == rg.GOAL).sum() == 0
    assert g2.labels[1, 1] == rg.GOAL and g2.labels[2, 2] == rg.GOAL
    assert rg.Grid(labels).with_goals((2, 1)).labels[2, 1] == rg.GOAL  # one flat cell
    with pytest.raises(GridError, match=r"inside an obstacle"):
        g.with_goals([(0, 0)])
    with pytest.raises(GridError, match=r"outside the grid of shape \(3, 3\)"):
        g.with_goals([(3, 0)])
    with pytest.raises(GridError, match="2 indices"):
        g.with_goals([(1, 1, 1)])


def test_from_masks():
    obs = np.zeros((2, 3), bool)
    obs[0, 0] = True
    goal = np.zeros((2, 3), bool)
    goal[1, 2] = True
    src = np.zeros((2, 3), bool)
    src[0, 2] = True
    g = rg.Grid.from_masks(obs, goal, src, periodic=(False, True))
    assert g.labels.tolist() == [[1, 0, 3], [0, 0, 2]]
    assert g.periodic == (False, True)
    free = ~obs
    assert rg.Grid.from_free_mask(free).labels.tolist() == [[1, 0, 0], [0, 0, 0]]


@pytest.mark.parametrize(
    "labels, match",
    [
        (np.array([0, 4]), "values in"),
        (np.array([-1, 0]), "values in"),
        (np.zeros((0, 3)), "must not be empty"),
        (np.array(2), "0-d"),
        (np.array([0.5, 2.0]), "non-integral"),
        (np.array([np.nan, 2.0]), "NaN"),
        (np.array(["a", "b"]), "integer array"),
    ],
)
def test_bad_labels(labels, match):
    with pytest.raises(GridError, match=match):
        rg.Grid(labels)


def test_errors_are_value_errors():
    with pytest.raises(ValueError):
        rg.Grid(np.array([7]))
    with pytest.raises(ResistGridError):
        rg.Grid(np.array([7]))


def test_spacing_scales_conductances():
    g = rg.Grid(np.zeros((3, 4)), spacing=(1.0, 2.0))
    g0, g1 = g.edge_conductances()
    # sheet conductance: prod(h) / h_a**2
    assert g0.shape == (2, 4) and np.allclose(g0, 2.0)
    assert g1.shape == (3, 3) and np.allclose(g1, 0.5)
    with pytest.raises(GridError, match="spacing"):
        rg.Grid(np.zeros(3), spacing=0.0)
    with pytest.raises(GridError, match="spacing"):
        rg.Grid(np.zeros(3), spacing=np.inf)


def test_per_edge_conductance_arrays():
    shape = (3, 4)
    g = rg.Grid(np.zeros(shape), periodic=(False, True),
                conductance=[np.full((2, 4), 2.0), np.full((3, 4), 3.0)])
    c0, c1 = g.edge_conductances()
    assert c0.shape == (2, 4) and c1.shape == (3, 4)  # periodic axis 1 has 4 pairs
    with pytest.raises(GridError, match=r"conductance\[1\] must have shape \(3, 4\)"):
        rg.Grid(np.zeros(shape), periodic=(False, True),
                conductance=[np.ones((2, 4)), np.ones((3, 3))])
    with pytest.raises(GridError, match="finite and > 0"):
        rg.Grid(np.zeros(shape), conductance=[np.ones((2, 4)), -np.ones((3, 3))])
    with pytest.raises(GridError, match="finite and > 0"):
        rg.Grid(np.zeros(shape), conductance=[np.full((2, 4), np.nan), np.ones((3, 3))])
    with pytest.raises(GridError, match="one array per axis"):
        rg.Grid(np.zeros(shape), conductance=[np.ones((2, 4))])
    with pytest.raises(GridError, match="conductance"):
        rg.Grid(np.zeros(shape), conductance=0.0)


def test_counts_and_repr():
    g = rg.gallery.room(8)
    assert g.counts() == {"free": 63, "obstacle": 0, "goal": 1, "source": 0}
    assert "Grid(shape=(8, 8)" in repr(g)
