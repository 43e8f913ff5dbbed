"""scikit-fem forms as loads of a model (:meth:`skfem_reissner.Model.load`).

A form load is a :class:`skfem.LinearForm` on the beam's basis
:func:`skfem_reissner.beam_basis` ``(beam.mesh)``: its test function ``v``
has the six components of the beam dofs, ``v[:3]`` the virtual displacement
and ``v[3:]`` the virtual rotation (spin, global basis), so the form is the
virtual work of a force (``v[:3]``) and a moment (``v[3:]``) per unit length
of the element chords (``dx`` of the basis). scikit-fem assembles it on the
basis; its vector, numbered like the basis (``6 * node + k``), enters the
model's load vector at the beam's dofs.

* Without a tangent the form is a dead load: assembled once, on the initial
  configuration, and scaled by the load factor.
* With ``tangent``, a :class:`skfem.BilinearForm`, the load depends on the
  configuration: both forms are assembled at every Newton iteration with

  - ``w["x"]``: the current centre-line positions (3 components, with
    ``.grad``; it replaces scikit-fem's ``w.x`` of the initial points);
  - ``w["u"]``: the displacement and the rotation vector (global basis,
    shortest: angle at most pi) of the nodes' rotations from their initial
    frames, interpolated like the dofs (6 components, the fields of
    :meth:`skfem_reissner.Result.dofs` minus the initial ones);
  - ``w["t"]``: the unit chord of the initial element (3 components), so
    that ``np.einsum("ij...,j...->i...", w["x"].grad, w["t"])`` is the
    derivative of the current positions along the initial chord.

  ``tangent(u, v, w)`` is the derivative of the load ``form(v, w)`` in the
  direction of the trial function ``u``: ``u[:3]`` a change of the
  positions, ``u[3:]`` a spin (the solver's rotation increments,
  ``q <- exp(u[3:] / 2) o q``). It enters the Newton matrix with a minus
  sign (a load that grows with the displacement softens), its element
  matrices taken from scikit-fem (``BilinearForm.elemental``) so the sparse
  pattern stays the beam's. ``scaled=False`` lets the load act in full at
  every load factor (a foundation, a reaction), otherwise it is scaled by
  the load factor like every other load.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.element import DiscreteField

from .. import _checks
from ..math import rotations as rot

__all__ = ["FormLoad"]


@dataclass(frozen=True)
class FormLoad:
    """A scikit-fem form acting as a load on a beam (see :meth:`Model.load`).

    It pickles (for :meth:`Result.save`, checkpoints, parallel sweeps) when
    its forms do, and also when they are made with the decorator at module
    level (``@LinearForm def load(v, w): ...``), which pickle by themselves
    cannot do: such a form is stored as a reference to its module's name.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> from skfem import LinearForm
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.load(beam, LinearForm(lambda v, w: v[2]))
    >>> load = model.form_loads[0]
    >>> load.tangent is None, load.scaled  # a dead load, scaled by the load factor
    (True, True)
    """

    beam: Any
    form: LinearForm
    tangent: BilinearForm | None = None
    scaled: bool = True

    def __reduce__(self):
        return (_form_load, (self.beam, _by_name(self.form), _by_name(self.tangent),
                             self.scaled))


def _by_name(form):
    """A decorated module-level form as ``(module, name)``, anything else as itself."""
    function = getattr(form, "form", None)
    module = getattr(function, "__module__", None)
    name = getattr(function, "__qualname__", "")
    if module is None or "<" in name:
        return form
    import importlib

    try:
        found = importlib.import_module(module)
        for part in name.split("."):
            found = getattr(found, part)
    except (ImportError, AttributeError):
        return form
    if found is form or (found is not function and getattr(found, "form", None) is function):
        return _FormName(module, name)
    return form


@dataclass(frozen=True)
class _FormName:
    module: str
    name: str

    def resolve(self):
        import importlib

        found = importlib.import_module(self.module)
        for part in self.name.split("."):
            found = getattr(found, part)
        return found


def _form_load(beam, form, tangent, scaled) -> FormLoad:
    def resolve(f):
        return f.resolve() if isinstance(f, _FormName) else f

    return FormLoad(beam, resolve(form), resolve(tangent), scaled)


def check_forms(form, tangent, scaled, here: str) -> bool:
    """Check the arguments of :meth:`Model.load`; the checked ``scaled``."""
    if isinstance(form, type) or not isinstance(form, LinearForm):
        raise _checks.InputTypeError(
            f"{here} form must be a skfem.LinearForm (a function decorated with @LinearForm), "
            f"got {form!r} ({type(form).__name__})")
    if form.form is None:
        raise _checks.InputTypeError(f"{here} form is a LinearForm without a function")
    if tangent is not None and (isinstance(tangent, type)
                                or not isinstance(tangent, BilinearForm)
                                or tangent.form is None):
        raise _checks.InputTypeError(
            f"{here} tangent must be a skfem.BilinearForm (the derivative of the load form), "
            f"got {tangent!r} ({type(tangent).__name__})")
    scaled = _checks.boolean(f"{here} scaled", scaled)
    if tangent is None and not scaled:
        raise _checks.InputError(
            f"{here} a dead form load (no tangent) scales with the load factor; scaled=False is "
            "for a configuration-dependent load (give tangent=...)")
    return scaled


class CompiledFormLoad:
    """A form load of a compiled model: its basis, dofs and evaluation at a state."""

    def __init__(self, load: FormLoad, label: str, first_node: int, initial) -> None:
        """``first_node``: the beam's first node in the numbering of the states
        ``initial`` and those evaluated later."""
        from ..mesh.dofs import beam_basis

        beam = load.beam
        self.load = load
        self.label = label
        self.basis = beam_basis(beam.mesh)
        self.nodes = slice(first_node, first_node + beam.nnodes)
        offset = 6 * first_node
        self.rows = offset + np.arange(6 * beam.nnodes)
        #: global dofs of the beam's elements, (nelems, 12), in the basis' local order
        self.dofs = np.ascontiguousarray(np.asarray(self.basis.element_dofs).T + offset,
                                         dtype=np.int64)
        tangents = self.basis.mapping.tangents
        self.chord = np.ascontiguousarray(np.broadcast_to(
            tangents[:, :, None], tangents.shape + (self.basis.X.shape[-1],)))
        self.p0 = initial.positions[:, self.nodes]
        self.q0 = initial.quaternions[:, self.nodes]
        # the last state's vector and matrices (a Newton iteration asks for each twice)
        self._vector: tuple | None = None
        self._matrices: tuple | None = None
        self._state_fields: tuple | None = None

    @property
    def follows(self) -> bool:
        """Whether the load depends on the configuration (it has a tangent)."""
        return self.load.tangent is not None

    def _fields(self, state) -> dict[str, Any]:
        """``w["x"]``, ``w["u"]``, ``w["t"]`` at a state (a new dict: scikit-fem edits it)."""
        if self._state_fields is None or self._state_fields[0] is not state:
            self._state_fields = (state, self._interpolated(state))
        return dict(self._state_fields[1])

    def _interpolated(self, state) -> dict[str, Any]:
        basis = self.basis
        p = state.positions[:, self.nodes]
        rel = rot.multiply(state.quaternions[:, self.nodes], rot.conjugate(self.q0))
        theta = rot.to_rotation_vector(rel, shortest=True)
        x = np.zeros((p.shape[1], 6))
        x[:, :3] = p.T
        xf = basis.interpolate(x.reshape(-1))
        u = np.concatenate([p - self.p0, theta]).T.reshape(-1)
        return {"x": DiscreteField(np.asarray(xf)[:3], grad=xf.grad[:3]),
                "u": basis.interpolate(u), "t": self.chord}

    def vector(self, state=None) -> np.ndarray:
        """The load vector of the beam's basis, (6 nnodes,), at a state (dead: initial)."""
        if not self.follows:
            return self._assemble_vector({})
        if self._vector is not None and self._vector[0] is state:
            return self._vector[1]
        F = self._assemble_vector(self._fields(state))
        self._vector = (state, F)
        return F

    def matrices(self, state) -> np.ndarray:
        """Element matrices of the load's derivative, (nelems, 12, 12): rows the load
        components (test), columns the dofs (trial)."""
        if self._matrices is not None and self._matrices[0] is state:
            return self._matrices[1]
        try:
            # scikit-fem's local matrices are [element, trial, test]
            A = np.asarray(self.load.tangent.elemental(self.basis, **self._fields(state))
                           .tolocal())
        except Exception as err:
            raise _checks.InputError(
                f"Model.load: {self.label}: the tangent form raised {type(err).__name__}: "
                f"{err}") from err
        A = np.ascontiguousarray(np.transpose(A, (0, 2, 1)))
        if A.shape != (self.dofs.shape[0], 12, 12) or not np.all(np.isfinite(A)):
            raise _checks.InputError(
                f"Model.load: {self.label}: the tangent form gives "
                + ("non-finite values" if A.shape == (self.dofs.shape[0], 12, 12) else
                   f"element matrices of shape {A.shape[1:]}, not (12, 12)"))
        self._matrices = (state, A)
        return A

    def _assemble_vector(self, w: dict[str, Any]) -> np.ndarray:
        try:
            F = np.asarray(self.load.form.assemble(self.basis, **w), dtype=float)
        except Exception as err:
            raise _checks.InputError(
                f"Model.load: {self.label}: the load form raised {type(err).__name__}: "
                f"{err}") from err
        if F.shape != (self.rows.size,) or not np.all(np.isfinite(F)):
            raise _checks.InputError(
                f"Model.load: {self.label}: the load form gives "
                + ("non-finite values" if F.shape == (self.rows.size,) else
                   f"a vector of shape {F.shape}, not ({self.rows.size},)"))
        return F
