"""The public API: curated exports, light import, stable names the issues promise."""

import importlib.metadata
import subprocess
import sys

import pytest

import resistgrid as rg


def test_every_exported_name_resolves():
    for name in rg.__all__:
        assert getattr(rg, name) is not None, name
    assert rg.__all__ == sorted(rg.__all__)


def test_version_comes_from_the_installed_metadata():
    assert rg.__version__ == importlib.metadata.version("resistgrid")


def test_promised_names():
    for obj in (rg.Grid, rg.solve, rg.streamline, rg.current_path, rg.blend, rg.load_map,
                rg.load_scenarios, rg.surface_normals, rg.spice.write_netlist,
                rg.spice.read_netlist, rg.arm.TwoLinkArm, rg.control.simulate,
                rg.study.monte_carlo, rg.gallery.problem_a, rg.gallery.problem_b):
        assert callable(obj)


def test_import_is_light():
    code = ("import sys, resistgrid; "
            "print(any(m in sys.modules for m in ('matplotlib', 'networkx', 'dask', 'PIL')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_lazy_name_is_resolved_once_and_is_the_submodules_own():
    code = ("import resistgrid as rg, resistgrid.paths as p; before = 'streamline' in vars(rg); "
            "f = rg.streamline; print(before, 'streamline' in vars(rg), f is p.streamline, "
            "rg.arm is __import__('resistgrid.arm').arm)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True", "True"]
    with pytest.raises(AttributeError, match="no_such_name"):
        getattr(rg, "no_such_name")  # noqa: B009 (the name is the point)
    assert "no_such_name" not in vars(rg)


def test_exceptions_subclass_builtins():
    assert issubclass(rg.GridError, ValueError) and issubclass(rg.NetlistError, ValueError)
    assert issubclass(rg.MapFormatError, rg.GridError)
    assert issubclass(rg.SimulatorNotFoundError, RuntimeError)
    assert issubclass(rg.SimulatorError, RuntimeError)
    for exc in (rg.GridError, rg.NetlistError, rg.SimulatorNotFoundError):
        assert issubclass(exc, rg.ResistGridError)
