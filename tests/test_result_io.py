"""Results travel: pickled (to worker processes), saved and loaded (npz)."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.interface.laws import TanhDamage


@pytest.fixture(scope="module")
def bed():
    """Two named layers, one on a damage foundation: histories and interface data."""
    sec = sr.Section(1e3, 1e3, 1e3, 1, 1, 1)
    a = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sec, name="a")
    b = sr.Beam(sr.line_mesh([0, 1, 0], [1, 1, 0], 4), sec)
    model = sr.Model([a, b])
    model.foundation(a, TanhDamage(200.0, 0.02, 0.01), name="bed")
    model.clamp(a, "start")
    model.clamp(b, "start")
    model.force(a, "end", [0, 1.0, 0])
    model.force(b, "end", [0, 0, 0.1])
    result = sr.solve(model, steps=4, load_factors=[1.0, 0.2])
    assert result.converged
    return result


def _same(r1, r2):
    for b1, b2 in zip(r1.model.beams, r2.model.beams):
        for s in range(len(r1.states)):
            assert np.array_equal(r1.positions(b1, s), r2.positions(b2, s))
            assert np.array_equal(r1.quaternions(b1, s), r2.quaternions(b2, s))
            assert np.array_equal(r1.reaction(b1, "start", s), r2.reaction(b2, "start", s))
        er1, er2 = r1.element_results(b1), r2.element_results(b2)
        assert all(np.allclose(er1[k], er2[k], rtol=1e-14, atol=0) for k in er1)
    for s in range(len(r1.states)):
        d1, d2 = r1.interface(0, s), r2.interface(0, s)
        assert d1.keys() == d2.keys()
        assert all(np.array_equal(d1[k], d2[k]) for k in d1)
    assert np.array_equal(r1.load_factors, r2.load_factors)
    assert r1.iterations == r2.iterations and r1.message == r2.message


def test_a_pickled_result_answers_like_the_original(bed):
    again = pickle.loads(pickle.dumps(bed))
    assert again.model is not bed.model
    _same(bed, again)
    # the copy's beams belong to the copy's model
    assert again.model.node_slice(again.model.beams[1]) == slice(9, 14)
    with pytest.raises(ValueError, match="not part of this model"):
        again.model.node_slice(bed.model.beams[0])


def test_a_copied_model_solves_like_the_original(bed):
    model = copy.deepcopy(bed.model)
    result = sr.solve(model, steps=4, load_factors=[1.0, 0.2])
    _same(bed, result)


def test_save_and_load(bed, tmp_path):
    path = bed.save(tmp_path / "bed.npz")
    with np.load(path) as data:  # plain arrays without pickle, but for the model blob
        assert data["positions"].shape == (len(bed.states), 3, 14)
        assert data["interface0_history"].shape[0] == len(bed.states)
    again = sr.load_result(path)
    _same(bed, again)
    assert again.model.interfaces[0].name == "bed"
