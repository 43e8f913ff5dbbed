"""Stiff bonds do not lock: bonded layers converge at second order for any bond stiffness.

Two closed forms of partial interaction, swept over the bond stiffness k = 1e2
... 1e12 EA/L^2 on two meshes (16 and 32 elements), for pairs stacked in y, in
z and at 30 degrees (docs/verification.md, "Partial interaction"):

* Newmark et al. (1951): slip between two bending layers (simply supported,
  uniform load);
* the twisting of two bonded layers about their bond line (clamped, a tip
  load on one layer): the antisymmetric half twists the pair, the differential
  bending of the layers restrains the warping at the clamp (Vlasov), and the
  bond's compliance adds a boundary layer of its own.

Each test asserts the observed order of the two meshes and an error below
(Le/l)^2, l the decay length of the problem. Then curved and pretwisted pairs,
whose second order is checked by self-convergence.
"""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.interface.laws import Linear
from skfem_reissner.math import rotations as rot

K_RATIOS = [1e2, 1e4, 1e6, 1e8, 1e10, 1e12]  # k L^2 / EA
MESHES = [16, 32]
STACKS = {"y": 0.0, "z": np.pi / 2, "30deg": np.pi / 6}


def _order(errs):
    return float(np.log2(abs(errs[0] / errs[1])))


def _layer(c0, c1, n, sec, q):
    """A straight layer from c0 to c1 (before the rotation q about x) and its frames."""
    mesh = sr.line_mesh(rot.rotate(q, np.asarray(c0, float)), rot.rotate(q, np.asarray(c1, float)),
                        n)
    frames = rot.multiply(q[:, None], sr.node_frames(sr.line_mesh(c0, c1, n)))
    return sr.Beam(mesh, sec, frames=frames)


# -- twisting about the bond line ---------------------------------------------

E, L, B, H = 1e4, 1.0, 0.04, 0.02  # layers B wide, H thick, side by side (y-stacked)
EA, EI2, EI3 = E * B * H, E * B * H**3 / 12, E * H * B**3 / 12
GJ = EI2 * B * B
GA = 100 * EA
P = 1e-9


def twist_rigid(EI, d):
    """Tip deflection of the loaded layer for a rigid bond (Vlasov).

    Symmetric half: the pair bends as two beams, ``P/2 L^3 / 3EI + P/2 L /
    GA``; antisymmetric half: the torque ``P d / 2`` twists the pair with
    Saint-Venant stiffness ``2 GJ`` and warping stiffness ``2 EI (d/2)^2``,
    warping restrained at the clamp: ``theta(L) = P d / 2 / (2 GJ) (L -
    tanh(mu L) / mu)``, ``mu^2 = 2 GJ / (2 EI (d/2)^2)``; the layer moves by
    ``d/2 theta(L)``.
    """
    mu = np.sqrt(2 * GJ / (2 * EI * (d / 2) ** 2))
    return (P / 2 * L**3 / (3 * EI) + P / 2 * L / GA
            + d / 2 * (P * d / 2) / (2 * GJ) * (L - np.tanh(mu * L) / mu))


def twist_partial(EI, d, k):
    """Tip deflection of the loaded layer for a bond of stiffness k per length.

    Two Timoshenko layers (EI, GA, GJ each, centroids d apart, bonded along
    their facing line). The antisymmetric half, with ``w`` the deflection of
    the loaded layer (the other moves by ``-w``), ``theta`` the twist of both
    and the bond gap ``g = d theta - 2 w``::

        w' = phi + V/GA,  phi' = M/EI,  M' = -V,  V' = -k g,
        theta' = T/GJ,    T' = (k d / 2) g,

    clamped (``w = phi = theta = 0``) at 0, ``V = P/2``, ``M = T = 0`` at L.
    Its modes: ``exp(lambda x)`` with ``lambda^2`` the roots of ``s^2 - k c s
    + 2 k / EI = 0``, ``c = 2/GA + d^2 / (2 GJ)``, and the two polynomial
    modes of a rigid bond (``2 w = d theta``, uniform twist). Exponentials are
    referred to the end they decay from, so that stiff bonds stay exact.
    """
    c = 2.0 / GA + d * d / (2.0 * GJ)
    root = np.sqrt(complex(k * k * c * c - 8.0 * k / EI))
    s1 = 0.5 * (k * c + root)
    lams = [sign * np.sqrt(s) for s in (s1, (2.0 * k / EI) / s1) for sign in (1, -1)]

    def mode(lam):  # (w, phi, V, M, theta, T) of exp(lam x) with g = 1
        V = k / lam
        th = -(k * d / 2) / (GJ * lam**2)
        return np.array([V * (1 / GA - 1 / (EI * lam**2)) / lam, -V / (EI * lam**2), V,
                         -V / lam, th, GJ * lam * th])

    def at(x):  # the six modes at x, columns
        cols = [np.array([d / 2, 0, 0, 0, 1, 0], dtype=complex),
                np.array([d * x / 2, d / 2, 0, 0, x, GJ], dtype=complex)]
        cols += [mode(lam) * np.exp(lam * (x - (0.0 if lam.real < 0 else L))) for lam in lams]
        return np.array(cols).T

    Y0, YL = at(0.0), at(L)
    M = np.vstack([Y0[[0, 1, 4]], YL[[2, 3, 5]]])
    scale = np.abs(M).max(axis=0)
    M = M / scale
    rows = np.abs(M).max(axis=1)
    coef = np.linalg.solve(M / rows[:, None], np.array([0, 0, 0, P / 2, 0, 0]) / rows) / scale
    return P / 2 * L**3 / (3 * EI) + P / 2 * L / GA + (YL @ coef)[0].real


def test_twisting_references():
    """The partial-interaction solution tends to the Vlasov closed form for a
    stiff bond (the layers' shear in differential bending adds 2e-7) and to
    two free cantilevers without one; the bond's boundary layer softens the
    pair by 2.4e-4 at k = 1e2 EA/L^2, by 1/sqrt(k) after."""
    for EI, d in ((EI2, B), (EI3, H)):
        assert twist_partial(EI, d, 1e12 * EA) == pytest.approx(twist_rigid(EI, d), rel=1e-6)
        free = P * L**3 / (3 * EI) + P * L / GA
        assert twist_partial(EI, d, 1e-12 * EA) == pytest.approx(free, rel=1e-9)
    soft = [twist_partial(EI2, B, kr * EA) / twist_rigid(EI2, B) - 1 for kr in (1e2, 1e4)]
    assert soft[0] == pytest.approx(2.39e-4, rel=0.01)
    assert soft[0] / soft[1] == pytest.approx(10, rel=0.01)


def _twist(n, k_ratio, stack):
    """Tip deflection of the loaded layer along the load / the partial closed
    form - 1. 'y': the layers side by side (centroids B apart), load across
    (z), warping by EI2; 'z': stacked in their thickness (H apart), load
    lateral (y), warping by EI3; '30deg': the y pair turned by 30 degrees
    about its axis."""
    sec = sr.Section(EA, GA, GA, GJ, EI2, EI3)
    if stack == "z":
        q = rot.from_rotation_vector(np.zeros(3))
        d, sa, sb, load, EI = H, [0, -H / 2], [0, H / 2], np.array([0, P, 0]), EI3
        ca, cb = (0, 0, H / 2), (0, 0, -H / 2)
    else:
        q = rot.from_rotation_vector(np.array([STACKS[stack], 0.0, 0.0]))
        d, sa, sb, load, EI = B, [-B / 2, 0], [B / 2, 0], np.array([0, 0, P]), EI2
        ca, cb = (0, B / 2, 0), (0, -B / 2, 0)
    a = _layer(ca, np.add(ca, (L, 0, 0)), n, sec, q)
    b = _layer(cb, np.add(cb, (L, 0, 0)), n, sec, q)
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.clamp(b, "start")
    k = k_ratio * EA / L**2
    model.interface(a, b, Linear(k), offset_a=sa, offset_b=sb)  # default settings
    model.force(a, "end", rot.rotate(q, load))
    result = sr.solve(model)
    assert result.converged
    w = rot.rotate(rot.conjugate(q), result.displacements(a)[:, -1]) @ load / P
    return w / twist_partial(EI, d, k) - 1.0


@pytest.mark.parametrize("stack", ["y", "z", "30deg"])
def test_twisting_about_the_bond_line_does_not_lock(stack):
    EI = EI3 if stack == "z" else EI2
    d = H if stack == "z" else B
    decay = 1.0 / np.sqrt(4 * GJ / (EI * d * d))  # Vlasov decay length l = 1/mu, L/2 here
    for kr in K_RATIOS:
        errs = [_twist(n, kr, stack) for n in MESHES]
        # measured |e| / (Le/l)^2 = 0.05 on every k (a locking bond: 18 at
        # 1e8 EA/L^2 on 32 elements)
        for n, e in zip(MESHES, errs):
            assert abs(e) < (L / n / decay) ** 2, (kr, n, e)
        # the bond's own boundary layer at the clamp, of width (k c)^-1/2 =
        # 1e-3 L (y) and 2e-3 L (z) at 1e2 EA/L^2, is far below the element
        # and carries 2.4e-4 (y) and 4.8e-4 (z) of the tip deflection at 1e2,
        # 10 times less at 1e4: comparable with the element's error (1.9e-4
        # on 32 elements), it sets the difference of two meshes there (order
        # 1.0-1.9 measured). From 1e6 on it is below 6e-6 and the two meshes
        # show the element's order: 1.95-2.03 measured (round-off of the
        # stiff bond at 1e8-1e12 in the last digits)
        if kr >= 1e6:
            assert _order(errs) == pytest.approx(2.0, abs=0.15), (kr, errs)


# -- Newmark: slip in bending ---------------------------------------------------

BIG = 1e9  # normal stiffness of the bond (no uplift) and GA of the layers


def newmark(K, q, span, EA1, EA2, EI1, EI2_, r):
    """Midspan deflection of the Newmark two-layer beam (docs/verification.md)."""
    EI0 = EI1 + EI2_
    EAs = 1.0 / (1.0 / EA1 + 1.0 / EA2)
    EIinf = EI0 + EAs * r**2
    alpha = np.sqrt(K * EIinf / (EAs * EI0))
    x = alpha * span / 2
    # the closed form cancels for alpha L << 1: its series there; sech
    # underflows to 0 for stiff bonds (alpha L / 2 > 710)
    if x < 0.05:
        bracket = 5 * x**4 / 24 - 61 * x**6 / 720 + 277 * x**8 / 8064
    else:
        bracket = alpha**2 * span**2 / 8 - 1 + (1 / np.cosh(x) if x < 700 else 0.0)
    return (5 * q * span**4 / (384 * EIinf)
            + (EIinf - EI0) / EIinf * q / (EI0 * alpha**4) * bracket)


def _newmark(n, k_ratio, angle, q_load=1e-6, n_b=None, a_on_top=True):
    """Midspan deflection / Newmark - 1; the layers stacked in z turned by
    ``angle`` about their axis (y for pi/2); ``n`` elements on layer A (the
    top one, or with ``a_on_top=False`` the bottom one), ``n_b`` (default
    ``n``) on layer B."""
    EA_, EI_, span = 1e4, 1.0, 1.0
    h = np.sqrt(12 * EI_ / EA_)
    sec = sr.Section(EA_, BIG, BIG, 1.0, EI_, EI_)
    q = rot.from_rotation_vector(np.array([angle, 0.0, 0.0]))
    n_b = n if n_b is None else n_b
    n_top, n_bot = (n, n_b) if a_on_top else (n_b, n)
    top = _layer((0, 0, h / 2), (span, 0, h / 2), n_top, sec, q)
    bot = _layer((0, 0, -h / 2), (span, 0, -h / 2), n_bot, sec, q)
    model = sr.Model([top, bot])
    model.fix(bot, "start", ["r^1", "r^2", "r^3", "theta^1"])
    model.fix(bot, "end", ["r^2", "r^3"])
    model.fix(top, "start", ["theta^1"])
    K = k_ratio * EA_ / span**2
    law = Linear([K, BIG, BIG])
    if a_on_top:
        model.interface(top, bot, law, offset_a=[0, 0, -h / 2], offset_b=[0, 0, h / 2])
    else:
        model.interface(bot, top, law, offset_a=[0, 0, h / 2], offset_b=[0, 0, -h / 2])
    model.distributed_force(top, rot.rotate(q, np.array([0, 0, -q_load])))
    result = sr.solve(model)
    assert result.converged
    w = -rot.rotate(rot.conjugate(q), result.displacements(bot)[:, n_bot // 2])[2]
    return w / newmark(K, q_load, span, EA_, EA_, EI_, EI_, h) - 1.0


@pytest.mark.parametrize("stack", ["z", "y", "30deg"])
def test_newmark_slip_converges_for_any_bond_stiffness(stack):
    angle = {"z": 0.0, "y": np.pi / 2, "30deg": np.pi / 6}[stack]
    # the slip decays from the supports over 1/alpha (0.035 L at 1e2 EA/L^2,
    # 3.5e-7 L at 1e12) and carries a share 1 / (alpha L)^2 of the
    # deflection; what is left is the bending of the span: l = L / pi
    decay = 1.0 / np.pi
    for kr in K_RATIOS:
        errs = [_newmark(n, kr, angle) for n in MESHES]
        # measured |e| / (Le/l)^2 = 0.08 on 16 elements, 0.02 on 32
        for n, e in zip(MESHES, errs):
            assert abs(e) < (1.0 / n / decay) ** 2, (kr, n, e)
        # measured 2.01 for every k and stack
        assert _order(errs) == pytest.approx(2.0, abs=0.1), (kr, errs)


# -- curved and pretwisted pairs: self-convergence ------------------------------


def _self_order(values):
    """Observed order from three meshes, each twice as fine as the previous."""
    v = np.asarray(values)
    return float(np.log2(abs((v[0] - v[1]) / (v[1] - v[2]))))


def _arc_pair(n, radial):
    """A quarter arc pair (R = 1) bonded by 1e8 EA/L^2, a tip load across the
    arc's plane on layer A: stacked out of the plane (z) or radially."""
    sec = sr.Section(EA, GA, GA, GJ, EI2, EI3)
    if radial:
        a = sr.Beam(sr.arc_mesh(1.0 + B / 2, np.pi / 2, n, start=(0, -B / 2, 0)), sec)
        b = sr.Beam(sr.arc_mesh(1.0 - B / 2, np.pi / 2, n, start=(0, B / 2, 0)), sec)
        face_a, face_b = [0, B / 2, 0], [0, -B / 2, 0]
    else:
        a = sr.Beam(sr.arc_mesh(1.0, np.pi / 2, n, start=(0, 0, H / 2)), sec)
        b = sr.Beam(sr.arc_mesh(1.0, np.pi / 2, n, start=(0, 0, -H / 2)), sec)
        face_a, face_b = [0, 0, -H / 2], [0, 0, H / 2]
    # the faces in the section basis of each layer's first node
    sa, sb = (rot.rotate(rot.conjugate(beam.frames[:, 0]), np.asarray(f, float))
              for beam, f in ((a, face_a), (b, face_b)))
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.clamp(b, "start")
    model.interface(a, b, Linear(1e8 * EA), offset_a=sa, offset_b=sb)
    model.force(a, "end", [0, 0, P])
    return sr.solve(model).displacements(a)[2, -1]


def _twisted_pair(n):
    """Two layers of a strip pretwisted by a quarter turn about its axis (each
    a helix of radius H/2 about it), bonded along the axis by 1e8 EA/L^2, a
    tip load on layer A along its wide direction G2."""
    sec = sr.Section(EA, GA, GA, 4 * EI2, EI2, EI3)
    r, turns = H / 2, 0.25
    pitch = np.sqrt(L**2 / turns**2 - (2 * np.pi * r) ** 2)
    phi = 2 * np.pi * turns * np.arange(n + 1) / n
    layers = []
    for sign in (1.0, -1.0):
        e1 = np.array([0.0, 0.0, sign])
        mesh = sr.helix_mesh(r, pitch, turns, n, axis=(1, 0, 0), radial=e1)
        out = np.cos(phi) * e1[:, None] + np.sin(phi) * np.cross([1.0, 0, 0], e1)[:, None]
        layers.append(sr.Beam(mesh, sec, frames=sr.node_frames(mesh, reference=out)))
    a, b = layers
    model = sr.Model(layers)
    model.clamp(a, "start")
    model.clamp(b, "start")
    model.interface(a, b, Linear(1e8 * EA), offset_a=[0, -H / 2], offset_b=[0, -H / 2])
    G2 = rot.rotate(a.frames[:, -1], np.array([0.0, 1.0, 0.0]))
    model.force(a, "end", P * G2)
    return sr.solve(model).displacements(a)[:, -1] @ G2


@pytest.mark.parametrize("case", ["arc z", "arc radial", "pretwisted"])
def test_curved_and_pretwisted_pairs_converge_at_second_order(case):
    meshes = [16, 32, 64]
    if case == "pretwisted":
        values = [_twisted_pair(n) for n in meshes]
    else:
        values = [_arc_pair(n, case == "arc radial") for n in meshes]
    # measured 2.02-2.17 (against 1024 elements: 2.00-2.13); a locking bond
    # gave 0.0-0.5 on the arcs
    assert _self_order(values) == pytest.approx(2.0, abs=0.25)


def _bonded_pair(n_top, n_bottom):
    import skfem_reissner as sr
    from skfem_reissner.interface.laws import Linear

    sec = sr.Section(1e4, 1e9, 1e9, 1.0, 1.0, 1.0)
    top = sr.Beam(sr.line_mesh([0, 0, 0.05], [1, 0, 0.05], n_top), sec, name="top")
    bottom = sr.Beam(sr.line_mesh([0, 0, -0.05], [1, 0, -0.05], n_bottom), sec, name="bottom")
    model = sr.Model([top, bottom])
    model.clamp(top, "start")
    model.clamp(bottom, "start")
    model.interface(top, bottom, Linear([1e4, 1e9, 1e9]), offset_a=[0, 0, -0.05],
                    offset_b=[0, 0, 0.05])
    return model


@pytest.mark.parametrize(("n_top", "n_bottom", "face"),
                         [(8, 8, True), (16, 8, False), (8, 16, True), (8, 12, False),
                          (12, 8, False)])
def test_nodes_of_layer_a_inside_elements_of_layer_b_are_named(n_top, n_bottom, face):
    # a stiff bond locks where a node of A (top) faces the inside of an element
    # of B (docs/index.md, "Meshes of bonded layers"): the interface says so
    # when it is compiled; B refining A (8 against 16) is free of locking
    import warnings

    from skfem_reissner.solvers.system import DiscreteSystem

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        comp = DiscreteSystem(_bonded_pair(n_top, n_bottom))
    assert comp.interfaces[0].meshes_face is face
    said = [str(w.message) for w in caught if "face the inside of" in str(w.message)]
    assert len(said) == (0 if face else 1)
    if not face:
        assert "A, beam 'top'" in said[0] and "B, beam 'bottom'" in said[0]
        assert "pass the coarser layer as A" in said[0]


def _slip_error(n_a, n_b, k_ratio=1e6, a_on_top=True):
    """Newmark's slip case (layers stacked in z) with n_a elements on layer A
    and n_b on layer B: midspan deflection / Newmark - 1."""
    return _newmark(n_a, k_ratio, 0.0, n_b=n_b, a_on_top=a_on_top)


def test_the_coarser_layer_as_a_bonds_non_matching_meshes_without_locking():
    # measured: matched 32/32 -7.7e-4; A 32 against B 64 (B refines A) -6.8e-4
    # (A on top) and -7.3e-4 (A below); A 64 against B 32 -0.135 (A's mid nodes
    # tied to B's chords), whichever beam is on top
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        matched = _slip_error(32, 32)
        for a_on_top in (True, False):
            assert abs(_slip_error(32, 64, a_on_top=a_on_top)) < 1.5 * abs(matched)
            assert _slip_error(64, 32, a_on_top=a_on_top) < -0.1
