"""Sparse assembly with a cached slot map, and the linear solve.

The sparsity pattern of a beam model does not change between Newton
iterations, so the map from element-matrix entries to storage slots is built
once (:class:`Assembler`) and every iteration only sums values into slots with
:func:`numpy.bincount` (or a compiled sweep). Two ways to solve:

* banded solves when the bandwidth of the free dofs is small (a chain of
  beam elements numbered along the chain has a half-bandwidth of 11), which
  is several times faster than a general sparse LU on these problems:
  :func:`~skfem_reissner.linalg.band_sweep.band_sweep_solve` sums each
  element into a ring of band columns just before its LU (threshold
  partial pivoting) reaches it and keeps only U, from both ends at once on
  two threads for large systems (:meth:`Assembler.band` forms the LAPACK
  band storage, for checks);
* CSR for SuperLU otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import _jit
from . import band as band_kernels
from . import band_sweep as sweep_kernels

__all__ = ["Assembler", "FactoredBlocks", "SingularMatrixError", "block_matvec"]


class SingularMatrixError(RuntimeError):
    """The assembled tangent is singular (a mechanism or a degenerate state)."""


class FactoredBlocks:
    """Element matrices given by factors, ``A[e] = left[e]^T right[e]``.

    The band assembly forms each block while it sums it, so the blocks are
    never stored; ``numpy.asarray`` gives them all, :meth:`matvec` and
    :meth:`diagonal` what the Newton step needs without forming them.
    Instead of ``right``, a ``middle`` of one 3 x 3 matrix per three rows of
    ``left`` may be given: ``right`` is then the block-diagonal ``middle``
    times ``left`` (the force stiffness of interface points, ``Pc^T D Pc``,
    stored as ``Pc`` and ``D``), formed only where it is used.

    Parameters
    ----------
    left : ndarray, shape (n, r, m)
    right : ndarray, shape (n, r, m), optional
    middle : ndarray, shape (n, r // 3, 3, 3), optional
        Exactly one of ``right`` and ``middle``.

    Examples
    --------
    >>> import numpy as np
    >>> left = np.array([[[1.0, 2.0]]])
    >>> fb = FactoredBlocks(left, 3.0 * left)
    >>> np.asarray(fb)[0].tolist(), fb.matvec(np.array([[1.0, 1.0]])).tolist()
    ([[3.0, 6.0], [6.0, 12.0]], [[9.0, 18.0]])
    >>> pc = np.array([[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]])
    >>> FactoredBlocks(pc, middle=2.0 * np.eye(3)[None, None]).diagonal().tolist()
    [[4.0, 4.0]]
    """

    def __init__(self, left: np.ndarray, right: np.ndarray | None = None, *,
                 middle: np.ndarray | None = None) -> None:
        if (right is None) == (middle is None):
            raise ValueError("give exactly one of right and middle")
        if left.ndim != 3:
            raise ValueError(f"left must be (n, r, m), got {left.shape}")
        if right is not None and left.shape != right.shape:
            raise ValueError(f"left {left.shape} and right {right.shape} must be equal (n, r, m)")
        if middle is not None:
            n, r, _ = left.shape
            if r % 3 or middle.shape != (n, r // 3, 3, 3):
                raise ValueError(f"middle {middle.shape} for left {left.shape}: "
                                 "expected (n, r // 3, 3, 3)")
        self.left = left
        self._right = right
        self.middle = middle

    @property
    def right(self) -> np.ndarray:
        """``right`` (formed from ``middle`` and ``left`` when given so)."""
        if self._right is not None:
            return self._right
        from .band_sweep import _factor_right

        return _factor_right((self.left, None, self.middle))

    @property
    def factors(self) -> tuple:
        """``(left, right)`` or ``(left, None, middle)``, as the band kernels take them."""
        return (self.left, self._right) if self.middle is None \
            else (self.left, None, self.middle)

    @property
    def shape(self) -> tuple[int, int, int]:
        n, _, m = self.left.shape
        return (n, m, m)

    def __array__(self, dtype: np.dtype | None = None, copy: bool | None = None) -> np.ndarray:
        """The blocks, formed (a new array: ``copy`` changes nothing)."""
        a = np.einsum("nri,nrj->nij", self.left, self.right)
        return a if dtype is None else a.astype(dtype)

    def __getitem__(self, e: int) -> np.ndarray:
        """Block ``e``, formed."""
        e = range(len(self))[e]  # a non-negative index (IndexError past the end)
        if self._right is not None:
            return self.left[e].T @ self._right[e]
        from .band_sweep import _factor_right

        right = _factor_right((self.left[e : e + 1], None, self.middle[e : e + 1]))[0]
        return self.left[e].T @ right

    def __len__(self) -> int:
        return self.left.shape[0]

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A[e] @ x[e]`` for every block, shape (n, m)."""
        return np.einsum("nri,nr->ni", self.left, np.einsum("nrj,nj->nr", self.right, x))

    def diagonal(self, offset: int = 0, axis1: int = 1, axis2: int = 2) -> np.ndarray:
        """Diagonals of the blocks, shape (n, m) (the signature of ``ndarray.diagonal``)."""
        if (offset, axis1, axis2) != (0, 1, 2):
            raise ValueError("only the main diagonal of each block")
        return np.einsum("nri,nri->ni", self.left, self.right)

    def copy(self) -> FactoredBlocks:
        """A copy with its own factors."""
        return FactoredBlocks(self.left.copy(), None if self._right is None
                              else self._right.copy(),
                              middle=None if self.middle is None else self.middle.copy())


def block_matvec(blocks: np.ndarray | FactoredBlocks, x: np.ndarray) -> np.ndarray:
    """``blocks[e] @ x[e]`` for every element, dense or factored blocks.

    Examples
    --------
    >>> import numpy as np
    >>> block_matvec(np.eye(2)[None] * 2.0, np.array([[1.0, 3.0]])).tolist()
    [[2.0, 6.0]]
    """
    if isinstance(blocks, FactoredBlocks):
        return blocks.matvec(x)
    return np.einsum("nij,nj->ni", blocks, x)


def _entry_pairs(groups: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of every entry of every element matrix, element
    after element (row-major within each): ``groups`` of ``(nelems, m)`` index
    arrays, concatenated."""
    rows = [np.repeat(g, g.shape[1], axis=1).ravel() for g in groups]
    cols = [np.tile(g, (1, g.shape[1])).ravel() for g in groups]
    return np.concatenate(rows), np.concatenate(cols)


class Assembler:
    """Cached assembly of element matrices on a fixed dof pattern.

    Parameters
    ----------
    element_dofs : ndarray, shape (nelems, m), or a list of such arrays
        Global dof indices of each element (rows of the element matrices);
        several groups (e.g. beam elements and point springs) may be given.
    ndofs : int
        Number of global dofs.
    free : ndarray of bool, shape (ndofs,)
        Dofs that are unknowns of the linear system; the others are
        eliminated (prescribed increments).
    max_bandwidth : int
        Use the banded solver when the half-bandwidth of the free system is
        at most this; otherwise SuperLU.

    Examples
    --------
    >>> import numpy as np
    >>> dofs = np.array([[0, 1], [1, 2]])
    >>> asm = Assembler(dofs, 3, np.array([False, True, True]))
    >>> k = np.array([[[2.0, -1.0], [-1.0, 2.0]]] * 2)
    >>> x = asm.solve(k, np.array([1.0, 1.0]))
    >>> np.round(x, 12).tolist()
    [0.428571428571, 0.714285714286]
    """

    #: fewest free unknowns for which the solve eliminates from both ends
    #: at once (one thread each) when numba has two threads: below it the
    #: fixed costs (two thread launches, the separator solve) ate the gain on
    #: the 2-core machines measured (two beam layers: no gain at 12000
    #: unknowns, 1.5 to 1.7 times faster at 24000)
    TWO_ENDED_MIN = 20000

    def __init__(
        self,
        element_dofs: np.ndarray | list[np.ndarray],
        ndofs: int,
        free: np.ndarray,
        max_bandwidth: int = 64,
    ) -> None:
        groups = [element_dofs] if isinstance(element_dofs, np.ndarray) else element_dofs
        groups = [np.asarray(d, dtype=np.int64) for d in groups]
        self.ndofs = ndofs
        self.free = np.asarray(free, dtype=bool)
        self.free_dofs = self._ordering(groups, ndofs, self.free)
        self.nfree = self.free_dofs.size
        index = -np.ones(ndofs, dtype=np.int64)
        index[self.free_dofs] = np.arange(self.nfree)
        self.free_index = index
        locs = [index[d] for d in groups]
        nf = self.nfree
        # half-bandwidth from each element's extreme free dofs (no pair arrays)
        hb = 0
        extremes = []  # per group: (largest, smallest free index) of each element
        for loc in locs:
            big = np.where(loc >= 0, loc, -1).max(axis=1, initial=-1)
            small = np.where(loc >= 0, loc, np.iinfo(np.int64).max).min(
                axis=1, initial=np.iinfo(np.int64).max)
            extremes.append((big, small))
            ok = big >= 0
            if ok.any():
                hb = max(hb, int((big[ok] - small[ok]).max()))
        self.half_bandwidth = hb
        self.banded = self.half_bandwidth <= max_bandwidth
        if self.banded:
            k = self.half_bandwidth
            self._ldab = 3 * k + 1
            self._nslots = self._ldab * nf
            # free index of every dof of every group: the band slot of entry
            # (row i, column j) is j * ldab + 2 k + i - j in the Fortran-ordered
            # storage (ldab, nf), so the sums go to LAPACK without a copy;
            # entries of constrained dofs (index -1) are skipped
            self._locs = tuple(np.ascontiguousarray(loc) for loc in locs)
            # the elements of all groups in the order of their first free
            # column: one sweep along the band zeroes and sums it while the
            # columns at hand are in cache
            sched_g, sched_e, first, last = [], [], [], []
            for g, (big, small) in enumerate(extremes):
                ok = np.flatnonzero(big >= 0)
                sched_g.append(np.full(ok.size, g, dtype=np.int64))
                sched_e.append(ok)
                first.append(small[ok])
                last.append(big[ok])
            first = np.concatenate(first)
            order = np.argsort(first, kind="stable")
            self._schedule = (np.concatenate(sched_g)[order], np.concatenate(sched_e)[order],
                              first[order], np.concatenate(last)[order])
            self._work = {}  # arrays of the compiled band solve, reused
            self._reverse = None  # plan of the two-ended solve, on first use
            self._plan_kept = None  # (blocks, planned sweep) of _planned_sweep
            self._absorb = self._absorb_plan()
            return
        rows, cols = _entry_pairs(locs)
        keep = (rows >= 0) & (cols >= 0)
        self._keep = keep
        rows, cols = rows[keep], cols[keep]
        # general sparse (CSR) storage for SuperLU
        ukey, slots = np.unique(rows * nf + cols, return_inverse=True)
        self._slots = slots
        self._nslots = ukey.size
        urow, ucol = np.divmod(ukey, nf)
        counts = np.bincount(urow, minlength=nf)
        self._indptr = np.concatenate([[0], np.cumsum(counts)])
        self._indices = ucol

    @staticmethod
    def _ordering(groups, ndofs: int, free: np.ndarray) -> np.ndarray:
        """Free dofs in an order with a small bandwidth.

        Nodes (6 consecutive dofs) keep the natural order when that is
        already banded (one chain); coupled layers are renumbered by reverse
        Cuthill-McKee on the node graph, which interleaves facing nodes.
        """
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        nnodes = -(-ndofs // 6)
        natural = np.flatnonzero(free)
        # groups hold whole nodes (6 dofs each); the node spread of an element
        # bounds the node bandwidth of the natural order
        nodes = [d[:, ::6] // 6 for d in groups if d.size]
        if not nodes or max(int((n.max(axis=1) - n.min(axis=1)).max()) for n in nodes) <= 2:
            return natural
        r, c = _entry_pairs(nodes)
        graph = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(nnodes, nnodes))
        perm = np.asarray(reverse_cuthill_mckee(graph, symmetric_mode=True))
        rank = np.empty(nnodes, dtype=np.int64)
        rank[perm] = np.arange(nnodes)
        if np.max(np.abs(rank[r] - rank[c])) >= np.max(np.abs(r - c)):
            return natural
        order = np.argsort(rank[natural // 6] * 6 + natural % 6, kind="stable")
        return natural[order]

    def _values(self, element_matrices: np.ndarray | list[np.ndarray]) -> np.ndarray:
        if isinstance(element_matrices, (np.ndarray, FactoredBlocks)):
            return np.asarray(element_matrices).reshape(-1)[self._keep]
        flat = np.concatenate([np.asarray(k).reshape(-1) for k in element_matrices])
        return flat[self._keep]

    def band(self, element_matrices: np.ndarray | list[np.ndarray]) -> np.ndarray:
        """The free-dof matrix in LAPACK band storage (banded assemblers only).

        Returns
        -------
        ndarray, shape (3 k + 1, nfree), Fortran-ordered
            Entry (i, j) at ``[2 k + i - j, j]``, k the half-bandwidth (the
            first k rows are the LU's fill-in space).
        """
        if not self.banded:
            raise ValueError("this assembler uses general sparse storage")
        return self._band_into(element_matrices, np.zeros(self._nslots + 1))

    def _groups(self, element_matrices) -> tuple[tuple, list]:
        """The element matrices of each group, checked: ``(mats, factors)``
        in the form of :func:`~skfem_reissner.linalg.band.band_assemble`."""
        mats = [element_matrices] if isinstance(element_matrices, (np.ndarray, FactoredBlocks)) \
            else list(element_matrices)
        if len(mats) != len(self._locs):
            raise ValueError(f"expected {len(self._locs)} groups of element "
                             f"matrices, got {len(mats)}")
        factors = [None] * len(mats)
        for g, (loc, m) in enumerate(zip(self._locs, mats)):
            if m.shape != (loc.shape[0], loc.shape[1], loc.shape[1]):
                raise ValueError(f"element matrices of shape {m.shape} for a group of "
                                 f"{loc.shape[0]} elements with {loc.shape[1]} dofs")
            if isinstance(m, FactoredBlocks):
                factors[g] = m.factors
            else:
                mats[g] = np.ascontiguousarray(m, dtype=float)
        return tuple(mats), factors

    def _band_into(self, element_matrices, summed: np.ndarray) -> np.ndarray:
        """Sum the matrices into ``summed`` (nslots + 1,); its content on entry is ignored."""

        mats, factors = self._groups(element_matrices)
        k, ldab = self.half_bandwidth, self._ldab
        band_kernels.band_assemble(self._schedule, self._locs, mats, k, ldab, summed,
                                   factors=factors)
        return summed[: self._nslots].reshape(self.nfree, self._ldab).T

    def _absorb_plan(self) -> dict | None:
        """Elements of group 0 whose dofs are a slot of an element of a larger
        group (a beam element of each layer in its pair block): the sweep
        can sum them within that block, when it is factored, instead of on
        their own. None when there are none (built once).

        Returns ``{"groups": {g: (nelems_g, nslots) arrays}, "schedule":
        ...}``, the schedule without the absorbed elements of group 0.
        """
        locs = self._locs
        if len(locs) < 2 or locs[0].shape[0] == 0:
            return None
        base = locs[0]
        n0, m0 = base.shape
        arrays, taken = {}, np.zeros(n0, dtype=bool)
        for g in range(1, len(locs)):
            nel, m = locs[g].shape
            if nel == 0 or m <= m0 or m % m0:
                continue
            slots = locs[g].reshape(nel * (m // m0), m0)
            rows, inv = np.unique(np.concatenate([base, slots]), axis=0, return_inverse=True)
            inv = inv.ravel()
            first = np.full(rows.shape[0], -1, dtype=np.int64)
            first[inv[:n0][::-1]] = np.arange(n0)[::-1]  # the lowest element of each row
            cand = first[inv[n0:]]
            cand[(cand >= 0) & taken[np.maximum(cand, 0)]] = -1  # taken by a group before
            # each element once: the first slot that matches it
            ok = np.flatnonzero(cand >= 0)
            _, keep = np.unique(cand[ok], return_index=True)
            a = np.full(slots.shape[0], -1, dtype=np.int64)
            a[ok[keep]] = cand[ok[keep]]
            if np.any(a >= 0):
                taken[a[a >= 0]] = True
                arrays[g] = a.reshape(nel, m // m0)
        if not arrays:
            return None
        g, e = self._schedule[0], self._schedule[1]
        keep = ~((g == 0) & taken[np.where(g == 0, e, 0)])
        return {"groups": arrays, "schedule": tuple(v[keep] for v in self._schedule)}

    def _sweep_plan(self, factors: list) -> tuple:
        """``(schedule, reverse, absorb)`` of the sweep for these factors: the
        element blocks of group 0 are summed within the blocks that take them
        in (:meth:`_absorb_plan`) when those are factored and group 0 is not."""
        plan = self._absorb
        use = (plan is not None and factors[0] is None
               and all(factors[g] is not None for g in plan["groups"]))
        two = self._two_ended() is not None
        if not use:
            return self._schedule, self._reversed(False) if two else None, None
        arrays = tuple(plan["groups"].get(g) for g in range(len(self._locs)))
        return plan["schedule"], self._reversed(True) if two else None, (0, arrays)

    def _two_ended(self) -> tuple | None:
        """The plan of the two-ended sweep of
        :func:`~skfem_reissner.linalg.band_sweep.band_sweep_solve` when numba has
        more than one thread and there are at least :attr:`TWO_ENDED_MIN`
        free unknowns, else None."""

        if not (self.nfree >= self.TWO_ENDED_MIN and _jit.numba.get_num_threads() > 1):
            return None
        return self._two_ended_plan()

    def _two_ended_plan(self) -> tuple | None:
        """``(schedule, locs, s, w)`` on the reversed numbering, or None when
        no separator fits (built on first use).

        The separator ``[s, s + w)`` is the run of whole nodes nearest the
        middle that is at least the half-bandwidth wide: inside a node the six
        unknowns are strongly coupled, so a pivot is rarely wanted across its
        boundary.
        """
        return self._reversed(merged=False)

    def _reversed(self, merged: bool) -> tuple | None:
        """The two-ended plan for the schedule with (``merged``) or without
        the absorbed elements (see :meth:`_two_ended_plan`)."""
        if self._reverse is None:
            self._reverse = {}
        if merged not in self._reverse:
            self._reverse[merged] = self._plan(
                self._absorb["schedule"] if merged else self._schedule)
        return self._reverse[merged] or None

    def _plan(self, schedule: tuple) -> tuple | bool:
        """The two-ended plan of :meth:`_two_ended_plan` on ``schedule``."""
        n, k = self.nfree, self.half_bandwidth
        plan = False
        node = self.free_dofs // 6
        starts = np.append(np.flatnonzero(np.diff(node, prepend=-1)), n)
        # for each start s, the first start at least k further on
        ends = starts[np.minimum(np.searchsorted(starts, starts + k), starts.size - 1)]
        w = ends - starts
        ok = (starts > 0) & (w >= k) & (w < 2 * k) & (starts + w < n)
        if np.any(ok):
            cand = np.flatnonzero(ok)
            bal = np.abs(2 * starts[cand] + w[cand] - n)  # |top - bottom|
            i = cand[np.argmin(bal)]
            g, e, first, last = schedule
            rfirst, rlast = n - 1 - last, n - 1 - first
            order = np.argsort(rfirst, kind="stable")
            sched = (g[order], e[order], rfirst[order], rlast[order])
            locs = tuple(np.where(loc >= 0, n - 1 - loc, -1) for loc in self._locs)
            plan = (sched, locs, int(starts[i]), int(w[i]))
        return plan

    def _planned_sweep(self, element_matrices):
        """The one-ended sweep of one group of dense element blocks planned once
        (:func:`~skfem_reissner.linalg.band_sweep.band_sweep_plan`), kept while the
        Newton iteration passes the same array (the element kernel's buffer,
        refilled every iteration); None for several groups (their arrays are
        new at every iteration: a plan would only hold them longer), factored
        blocks, an array that needs a copy, or the two-ended sweep."""
        if isinstance(element_matrices, (list, tuple)):
            if len(element_matrices) != 1:
                return None
            element_matrices = element_matrices[0]
        kept = self._plan_kept
        if kept is not None and kept[0] is element_matrices:
            return kept[1]
        m = element_matrices
        if not (isinstance(m, np.ndarray) and m.dtype == np.float64 and m.flags.c_contiguous
                and len(self._locs) == 1):
            return None
        if self._two_ended() is not None:
            return None

        checked, factors = self._groups(m)
        schedule, _, absorb = self._sweep_plan(factors)
        plan = sweep_kernels.band_sweep_plan(schedule, self._locs, checked,
                                            self.half_bandwidth, self.nfree, factors=factors,
                                            work=self._work, absorb=absorb)
        self._plan_kept = (m, plan)  # the array is held: its id stays its own
        return plan

    def solve(self, element_matrices: np.ndarray, rhs_free: np.ndarray) -> np.ndarray:
        """Assemble the free-dof matrix and solve ``K x = rhs``.

        Parameters
        ----------
        element_matrices : ndarray, shape (nelems, m, m), or a list of such
            One array per dof group given at construction.
        rhs_free : ndarray, shape (nfree,)

        Returns
        -------
        ndarray, shape (nfree,)

        Raises
        ------
        SingularMatrixError
            If the factorisation meets an exactly zero pivot or the solution
            is not finite. Near-singular matrices are not rejected here:
            mechanisms are diagnosed up front by the solver, and a
            degenerate direction whose residual vanishes (a symmetric
            bifurcation state) does no harm to the step.
        """
        if self.banded:

            k = self.half_bandwidth
            planned = self._planned_sweep(element_matrices)
            if planned is not None:
                x, info = planned(rhs_free)
            else:
                mats, factors = self._groups(element_matrices)
                schedule, reverse, absorb = self._sweep_plan(factors)
                x, info = sweep_kernels.band_sweep_solve(
                    schedule, self._locs, mats, k, self.nfree, rhs_free, factors=factors,
                    reverse=reverse, work=self._work, absorb=absorb)
            if info > 0:
                raise SingularMatrixError(f"zero pivot at free dof {info - 1}")
            if info < 0:  # pragma: no cover - argument error
                raise ValueError(f"band sweep argument {-info} invalid")
            # the sum is finite when every entry is (the full test only otherwise)
            if not math.isfinite(float(x.sum())) and not np.all(np.isfinite(x)):
                raise SingularMatrixError("non-finite solution")
            return x
        data = np.bincount(self._slots, self._values(element_matrices), self._nslots)
        A = sp.csc_matrix(
            sp.csr_matrix((data, self._indices, self._indptr), shape=(self.nfree,) * 2)
        )
        try:
            lu = spla.splu(A)
        except RuntimeError as err:
            raise SingularMatrixError(str(err)) from err
        x = lu.solve(rhs_free)
        if not np.all(np.isfinite(x)):
            raise SingularMatrixError("non-finite solution")
        return x
