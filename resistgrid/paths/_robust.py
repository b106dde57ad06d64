"""The precision policy: which form of a field a path descends.

A plain Dirichlet potential rounds to the high rail far from the goal and
loses its descent there; the robust form (:func:`resistgrid.solve_robust`)
keeps it.  ``robust="auto"`` switches to it only where the float64 field has
lost the descent at some goal-connected cell.
"""

from __future__ import annotations

from .._validation import check_choice
from ..exceptions import ParameterError
from ..precision import solve_robust
from ._faces import descent_faces, field_cache

__all__ = ["choose_field", "needs_robust"]


def needs_robust(fld) -> bool:
    """A plain Dirichlet field (or a k > 0 blend) whose float64 potential has
    lost the descent somewhere in the goal-connected free space."""
    blend = fld.is_blend
    if fld.representation != "phi" or (fld.bc != "dirichlet" and not blend):
        return False
    if blend and (fld.k == 0 or fld.dirichlet.bc != "dirichlet"):
        return False
    per_field = field_cache(fld)  # a scan of every face: once per field, with its faces
    if "needs_robust" not in per_field:
        fc = descent_faces(fld)
        ok = ((fc.vplus > 0) | (fc.vminus < 0)).any(axis=0)
        per_field["needs_robust"] = bool((fc.connected & ~ok).any())
    return per_field["needs_robust"]


def _robust_blend(fld):
    """A copy of a k-blend that descends its Dirichlet part in the log form
    wherever the Neumann part carries no current (cached on the field)."""
    per_field = field_cache(fld)
    if "robust_blend" not in per_field:
        per_field["robust_blend"] = fld.with_robust_dirichlet(_robust_companion(fld.dirichlet))
    return per_field["robust_blend"]


def _robust_companion(fld):
    """The precision-robust field of the same problem (cached on the field)."""
    per_field = field_cache(fld)
    if "robust_field" not in per_field:
        net = fld.network
        per_field["robust_field"] = solve_robust(
            fld.grid, bc=fld.bc, wall=net.wall, high=net.high, low=net.low, network=net
        )
    return per_field["robust_field"]


def choose_field(fld, robust):
    """The field a path descends for the option ``robust`` ("auto", True,
    False): ``fld`` itself, its robust companion or its robust blend."""
    check_choice("robust", robust if isinstance(robust, str) else str(robust),
                 ("auto", "True", "False"))
    blend = fld.is_blend
    if robust is True or robust == "True":
        if fld.representation == "phi":
            if blend and fld.k > 0:
                return _robust_blend(fld)
            if fld.bc != "dirichlet":
                raise ParameterError("robust=True needs a Dirichlet field or a blend with "
                                     f"k > 0; got bc={fld.bc!r}")
            return _robust_companion(fld)
        return fld
    if robust == "auto" and needs_robust(fld):
        return _robust_blend(fld) if blend else _robust_companion(fld)
    return fld
