"""BLAS runs on one thread while the solvers run, and the caller's setting comes back."""

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import skfem_reissner as sr


def _blas_threads() -> set[int]:
    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


class _Record(sr.StepObserver):
    def __init__(self):
        self.seen: list[set[int]] = []

    def stored(self, result, step):
        self.seen.append(_blas_threads())


def _cantilever():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.5, 0.0])
    return model


@pytest.mark.parametrize("solver", [sr.solve, sr.solve_path])
def test_solvers_run_blas_on_one_thread_and_restore_it(solver):
    if not _blas_threads():
        pytest.skip("no BLAS library that threadpoolctl knows")
    # two threads outside (as on a 2-core machine): inside every step sees one
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        observer = _Record()
        kwargs = {"max_steps": 3} if solver is sr.solve_path else {"steps": 2}
        result = solver(_cantilever(), observer=observer, **kwargs)
        after = _blas_threads()
    assert result.load_factors.size >= 2 and observer.seen
    assert all(s == {1} for s in observer.seen)
    assert after == before


def test_estimate_runs_blas_on_one_thread(monkeypatch):
    if not _blas_threads():
        pytest.skip("no BLAS library that threadpoolctl knows")
    from skfem_reissner.solvers import estimates

    result = sr.solve(_cantilever())
    seen = []
    original = estimates._coarse_solve

    def spy(*args, **kwargs):  # the estimate's coarse Newton, called lazily after the solve
        seen.append(_blas_threads())
        return original(*args, **kwargs)

    monkeypatch.setattr(estimates, "_coarse_solve", spy)
    with threadpool_limits(limits=2, user_api="blas"):
        assert float(result.error_estimate) > 0.0
    assert seen and all(s == {1} for s in seen)
