"""Max deformation of every one-bar addition to a partial structure from one factorisation.

Adding bar b to a partial structure P changes a few pseudo-elements of the reduced system (b's own
segments and connectors, the condensed variants at nodes next to b): on the DOFs T they touch,
T = O (nodes P already has) + N (nodes b brings), the stiffness grows by a small dense dK and the
loads by df. The N block is eliminated first (a bordered system, as condensation does):

    dK' = dK_OO - dK_ON dK_NN^-1 dK_NO,   df' = df_O - dK_ON dK_NN^-1 df_N,

then the update on O is a Woodbury one on K(P), with Z = K(P)^-1 E_U for the union U of every
candidate's O:

    Z_OO = L L^T,   M = I + L^T dK' L,   u_O = L M^-1 L^-1 (u_O(P) + Z_OO df'),
    u(P + b) = u(P) + Z (df' - dK' u_O),   u_N = dK_NN^-1 (df_N - dK_NO u_O).

K(P + b) is positive definite exactly when dK_NN and M are (K(P) being so: M is congruent to the
Schur complement of the rest onto O, Z_OO^-1 + dK'). Every node's translation is u(P) plus Z times
each candidate's (df' - dK' u_O) (one sparse product for all candidates), then the nodes b brings
and the condensed nodes whose variant b changes are put in from u_O, u_N.

u(P) and Z are kept from call to call: when the next partial structure is P plus a candidate of
the last call (a greedy sequence's next step), they are updated by that candidate's block inverse
(Q = Z_O L^-T: K^-1 on the old DOFs becomes K^-1 - Q (I - M^-1) Q^T, the new DOFs' columns follow
from dK_NN^-1 and Q), no factorisation; K(P) is factored afresh (one numeric factorisation, one
multi-right-hand-side solve for U) every REFRESH updates, or when a candidate needs a DOF not held.

The result is an estimate of what ``StructuralModel.analyze`` gives: both solve the same reduced
system, rounded differently (relative differences up to ~1e-10 on well-conditioned frames, ~1e-6
on the assembly arches, whose condition numbers reach 1e12), so callers that rank by the last bits
re-solve the close ones with ``analyze``. ``None`` where this path does not decide: floating parts,
a matrix that is not positive definite or close to it (a mechanism, or nearly one).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

import numpy as np

from .solver import NotPositiveDefinite

# (StructuralModel of .model is named as a string: model.py imports this module)

#: smallest squared pivot of M's Cholesky factor this path accepts (M = I + congruent growth: ~1 and up)
MIN_PIVOT = 1e-8
#: smallest squared pivot of the new nodes' stiffness dK_NN, relative to its largest diagonal entry
MIN_PIVOT_NEW = 1e-12
#: updates of K(built)^-1 before it is factored afresh (rounding of the updates accumulates)
REFRESH = 32


_BLAS = []


def _one_blas_thread():
    """A context in which numpy's BLAS runs on one thread (with threadpoolctl, else a no-op): the
    matrices here are a few hundred wide, and a second BLAS thread made the estimates 2.5-3x
    slower in CPU and wall time on the shared 2-core machine (tower of 400 elements: 11.6 s, 3.5 s)."""
    if not _BLAS:
        try:
            # scipy.linalg (solve_triangular, below) brings its own OpenBLAS: loaded first, so that the
            # controller, which sees only the libraries loaded when it is made, limits it too (without it
            # the FEA of bench/scale.py's towers took 2-3x longer once validation stopped loading scipy)
            import scipy.linalg  # noqa: F401
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController().select(user_api="blas"))
        except ImportError:       # pragma: no cover - an install without threadpoolctl
            _BLAS.append(None)
    return _BLAS[0].limit(limits=1) if _BLAS[0] is not None else contextlib.nullcontext()


def _cholesky(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched Cholesky factors of (F, t, t) matrices and which ones are positive definite
    (the factor of one that is not is the identity)."""
    try:
        return np.linalg.cholesky(A), np.ones(len(A), dtype=bool)
    except np.linalg.LinAlgError:
        L = np.empty_like(A)
        ok = np.ones(len(A), dtype=bool)
        for i, a in enumerate(A):
            try:
                L[i] = np.linalg.cholesky(a)
            except np.linalg.LinAlgError:
                L[i] = np.eye(len(a))
                ok[i] = False
        return L, ok


class Additions:
    """One-bar additions to the partial structures of one model (made once, by ``model.additions``)."""

    def __init__(self, model: "StructuralModel") -> None:
        self.model = m = model
        cond = m.cond
        nk = cond.n_kept
        npe = len(m.pdof)
        self.pk = np.zeros((npe, 18, 18))     # every pseudo-element's matrix and loads on its 18 DOFs
        self.pk[:nk, :12, :12] = m.ke[cond.kept]
        self.pk[nk:] = cond.vk
        self.pf = np.zeros((npe, 18))
        self.pf[:nk, :12] = m.fe[cond.kept]
        self.pf[nk:] = cond.vf
        self.nk = nk
        self.nf = len(m.free_nodes)
        self.nrow = self.nf + len(cond.m_nodes)     # translation rows: free nodes, then condensed nodes
        self.row_of_var = self.nf + cond.var_m
        self.bits = 1 << np.arange(cond.inc.shape[1])
        self.tr = (6 * np.arange(self.nf)[:, None] + np.arange(3)).ravel()   # translation DOFs
        self._state: Optional["_State"] = None
        self._step: Optional["_Step"] = None
        self.factorisations = 0

    def _pseudo_masks(self, P: np.ndarray) -> np.ndarray:
        """(F, n_pseudo) pseudo-element masks of F bar presence masks (F, n_bars + 1)."""
        m = self.model
        cond = m.cond
        P = P.copy()
        P[:, m.n_bars] = m.connectors == "both"
        a, b = P[:, m.own[:, 0]], P[:, m.own[:, 1]]
        em = a & b if m.connectors == "both" else a | b
        ext = np.concatenate([em, np.zeros((len(P), 1), dtype=bool)], axis=1)
        codes = ext[:, cond.inc].astype(np.int64) @ self.bits
        return np.concatenate([em[:, cond.kept], codes[:, cond.var_m] == cond.var_code], axis=1)

    def max_displacements(self, built: Iterable[int], candidates: Sequence[int]) -> dict[int, Optional[float]]:
        """Bar id -> max nodal translation (m) of ``built`` plus that bar (an estimate, see the module);
        None where it does not decide. The candidates must be absent from ``built``."""
        with _one_blas_thread():
            return self._max_displacements(built, candidates)

    def _max_displacements(self, built: Iterable[int], candidates: Sequence[int]) -> dict[int, Optional[float]]:
        m = self.model
        cond = m.cond
        n = m.solver.n
        key = frozenset(int(b) for b in built)
        present = m._bar_mask(key)
        cands = [int(c) for c in candidates]
        out: dict[int, Optional[float]] = {c: None for c in cands}
        if present[:m.n_bars].any() and m._floating(present):
            return out
        pmask0 = cond.pseudo_mask(m.element_mask(present)) if key else np.zeros(len(m.pdof), dtype=bool)
        pf0 = pmask0.astype(float)
        allv = m._stack @ pf0
        vals, f0, inc0 = allv[:m._nv], allv[m._nv:m._nf], allv[m._nf:]
        active0 = inc0 > 0.0
        act0 = np.repeat(active0, 6)
        ks = [m.bar_index[c] for c in cands]
        if any(present[k] for k in ks):
            raise ValueError("a candidate is built already")
        keep = []
        pbits = int.from_bytes(np.packbits(present[:m.n_bars], bitorder="little").tobytes(), "little")
        for i, k in enumerate(ks):
            if (m.gbits >> k) & 1 or m.adj_bits[k] & pbits:   # joined to a grounded part: not floating
                keep.append(i)
                continue
            present[k] = True
            if not m._floating(present):
                keep.append(i)
            present[k] = False
        if not keep:
            return out
        cands = [cands[i] for i in keep]
        F = len(cands)
        P = np.repeat(present[None, :], F, axis=0)
        P[np.arange(F), [ks[i] for i in keep]] = True
        pm1 = self._pseudo_masks(P)
        pc, pp = np.nonzero(pm1 != pmask0[None, :])          # changed (candidate, pseudo-element) pairs
        sign = np.where(pm1[pc, pp], 1.0, -1.0)
        dofs = m.pdof[pp]                                     # (pairs, 18), -1: fixed or padding
        # each candidate's DOFs T: old ones (O) first, then new ones (N), in DOF order
        valid = dofs >= 0
        cd = np.repeat(pc, 18).reshape(-1, 18)
        lin_key = (cd * n + dofs)[valid]
        key_u = np.unique(lin_key)
        kc, kd = key_u // n, key_u % n
        knew = ~act0[kd]
        order = np.lexsort((kd, knew, kc))                    # by candidate, old before new, DOF
        kc, kd, knew = kc[order], kd[order], knew[order]
        start = np.searchsorted(kc, np.arange(F + 1))
        t = np.diff(start)
        tn = np.bincount(kc[knew], minlength=F)
        to = t - tn
        tmax = int(t.max()) if F else 0
        slot = np.arange(len(kc)) - start[kc]                 # local index of each (candidate, DOF)
        lookup = np.empty(len(key_u), dtype=np.int64)
        lookup[order] = slot
        loc = np.full(dofs.shape, tmax, dtype=np.int64)      # tmax: a dump slot for fixed DOFs
        loc[valid] = lookup[np.searchsorted(key_u, lin_key)]
        S = tmax + 1
        # dK and df per candidate on its local DOFs (dump slot last, then cleared)
        lin = (pc[:, None, None] * S + loc[:, :, None]) * S + loc[:, None, :]
        dK = np.bincount(lin.ravel(), (sign[:, None, None] * self.pk[pp]).ravel(),
                         minlength=F * S * S).reshape(F, S, S)
        df = np.bincount((pc[:, None] * S + loc).ravel(), (sign[:, None] * self.pf[pp]).ravel(),
                         minlength=F * S).reshape(F, S)
        dK[:, tmax, :] = 0.0
        dK[:, :, tmax] = 0.0
        df[:, tmax] = 0.0
        dof_of = np.full((F, S), -1, dtype=np.int64)
        dof_of[kc, slot] = kd
        # O and N blocks (padding -> the dump slot)
        omax, nmax = int(to.max()), int(tn.max())
        ar_o, ar_n = np.arange(omax), np.arange(nmax)
        fr = np.arange(F)[:, None]
        iO = np.where(ar_o[None, :] < to[:, None], ar_o[None, :], tmax)
        iN = np.where(ar_n[None, :] < tn[:, None], to[:, None] + ar_n[None, :], tmax)
        gO, gN = dof_of[fr, iO], dof_of[fr, iN]               # (F, omax), (F, nmax): DOF or -1
        state = self._state_for(key, np.unique(gO[gO >= 0]), pf0, vals, f0, active0)
        if state is None:
            return out
        u0, ZT, col, k = state.u, state.ZT, state.col, state.k
        fi = fr[:, :, None]
        Koo = dK[fi, iO[:, :, None], iO[:, None, :]]
        Kon = dK[fi, iO[:, :, None], iN[:, None, :]]
        Knn = dK[fi, iN[:, :, None], iN[:, None, :]]
        fO, fN = df[fr, iO], df[fr, iN]
        padn, pado = gN < 0, gO < 0
        Knn[:, ar_n, ar_n] += padn                             # padding: unit diagonal, no coupling
        ok = np.ones(F, dtype=bool)
        if nmax:
            Cn, okn = _cholesky(Knn)
            okn &= (np.min(np.diagonal(Cn, axis1=1, axis2=2), axis=1) ** 2
                    >= MIN_PIVOT_NEW * np.max(np.diagonal(Knn, axis1=1, axis2=2), axis=1))
            ok &= okn
            Knn = np.where(okn[:, None, None], Knn, np.eye(nmax))
            X = np.linalg.solve(Knn, np.concatenate([Kon.transpose(0, 2, 1), fN[:, :, None]], axis=2))
            Xk, Xf = X[:, :, :omax], X[:, :, omax]
            Kp = Koo - Kon @ Xk
            fp = fO - np.einsum("fij,fj->fi", Kon, Xf)
        else:
            Xk, Xf = np.zeros((F, 0, omax)), np.zeros((F, 0))
            Kp, fp = Koo, fO
        gr = np.where(pado, n, gO)
        gcol = col[gr]
        ZOO = ZT[gcol[:, None, :], gr[:, :, None]]
        ZOO[:, ar_o, ar_o] += pado
        ZOO = 0.5 * (ZOO + ZOO.transpose(0, 2, 1))
        L, okz = _cholesky(ZOO)
        ok &= okz
        M = np.eye(omax) + L.transpose(0, 2, 1) @ Kp @ L
        M = 0.5 * (M + M.transpose(0, 2, 1))
        C, okm = _cholesky(M)
        ok &= okm
        if omax:
            ok &= np.min(np.diagonal(C, axis1=1, axis2=2), axis=1) ** 2 >= MIN_PIVOT
            uO0 = u0[gr] + np.einsum("fij,fj->fi", ZOO, fp)
            y = np.linalg.solve(L, uO0[:, :, None])
            y = np.linalg.solve(M, y)
            uO = (L @ y)[:, :, 0]
        else:
            uO = np.zeros((F, 0))
        wO = fp - np.einsum("fij,fj->fi", Kp, uO)
        uN = Xf - np.einsum("fij,fj->fi", Xk, uO)
        # translations of every node: the built part's, plus Z times every candidate's wO (one product)
        import scipy.sparse as sp

        nz = ~pado
        W = sp.csr_matrix((wO[nz], (np.repeat(fr, omax, axis=1)[nz], gcol[nz])), shape=(F, max(k, 1)))
        D = (W @ ZT[:max(k, 1), :n]).T + u0[:n, None]         # (n, F): every candidate's u on the old DOFs
        vsel = np.flatnonzero(pmask0[self.nk:])
        Xc = np.zeros((self.nrow, 3, F))
        Xc[:self.nf] = D.reshape(self.nf, 6, F)[:, :3, :]
        if len(vsel):                      # condensed nodes present: recovered from their neighbours
            rows = (6 * vsel[:, None] + np.arange(3)).ravel()
            Xc[self.row_of_var[vsel]] = ((self.model._recover[rows] @ D).reshape(len(vsel), 3, F)
                                         + cond.var_g[vsel, :3, None])
        # u on each candidate's local DOFs (dump slot: 0), for the nodes it brings and changed variants
        uT = np.zeros((F, S))
        uT[fr, iO] = np.where(pado, 0.0, uO)
        uT[fr, iN] = np.where(padn, 0.0, uN)
        uT[:, tmax] = 0.0
        newd = knew & (kd % 6 < 3)
        Xc[kd[newd] // 6, kd[newd] % 6, kc[newd]] = uT[kc[newd], slot[newd]]
        isv = pp >= self.nk
        rem = isv & (sign < 0)
        Xc[self.row_of_var[pp[rem] - self.nk], :, pc[rem]] = 0.0
        add = isv & (sign > 0)
        if add.any():
            v = pp[add] - self.nk
            uNv = uT[pc[add][:, None], loc[add]]                       # (k, 18)
            Xc[self.row_of_var[v], :, pc[add]] = np.einsum("kij,kj->ki", cond.var_G[v, :3], uNv) + cond.var_g[v, :3]
        norms = np.einsum("rcf,rcf->rf", Xc, Xc).max(axis=0)
        ok &= np.isfinite(norms) & np.all(np.isfinite(uT), axis=1)
        index = {}
        for i, c in enumerate(cands):
            if ok[i]:
                out[c] = float(np.sqrt(norms[i]))
                index[c] = i
        self._step = _Step(key, index, to, tn, gO, gN, gcol, L, M, Xk, Knn, wO, uN)
        return out

    # -- K(built)^-1 on the DOFs the candidates touch: factored afresh, or updated by the last step's choice
    def _state_for(self, key: frozenset, needed: np.ndarray, pf0, vals, f0, active0) -> Optional["_State"]:
        s = self._state
        if s is not None and s.built != key:
            s = self._advance(key)
        if s is not None and (s.age >= REFRESH or np.any(s.col[needed] == s.cap)):
            s = None
        if s is None:
            s = self._factor(key, needed, pf0, vals, f0, active0)
        elif 4 * (s.k - len(needed)) > s.k:          # many columns no longer needed: drop them
            s.keep(needed)
        self._state = s
        self._step = None
        return s

    def _factor(self, key: frozenset, needed: np.ndarray, pf0, vals, f0, active0) -> Optional["_State"]:
        """Factor K(built) (the pattern's numeric factorisation) and solve for the needed DOFs."""
        solver = self.model.solver
        n = solver.n
        s = _State(key, n, max(64, 2 * len(needed)))
        if not key:
            return s
        try:
            u = solver.solve(pf0, np.repeat(~active0, 6), f0, values=vals)
        except NotPositiveDefinite:
            return None
        if not np.all(np.isfinite(u)):
            return None
        self.factorisations += 1
        s.u[:n] = u
        if len(needed):
            E = np.zeros((n, len(needed)))
            E[needed, np.arange(len(needed))] = 1.0
            s.append(needed, solver.resolve(E).T)
        return s

    def _advance(self, key: frozenset) -> Optional["_State"]:
        """The state of ``key`` = the last state's structure plus one of the candidates the last call
        decided, by the bordered Woodbury update of that candidate (no factorisation); None otherwise."""
        s, st = self._state, self._step
        if s is None or st is None or st.built != s.built or len(key) != len(s.built) + 1 or not key > s.built:
            return None
        (c,) = key - s.built
        i = st.index.get(c)
        if i is None:
            return None
        from scipy.linalg import solve_triangular

        o, nn = int(st.to[i]), int(st.tn[i])
        Od, Nd, Oc = st.gO[i, :o], st.gN[i, :nn], st.gcol[i, :o]
        L, Xk = st.L[i, :o, :o], st.Xk[i, :nn, :o]
        Minv = np.linalg.inv(st.M[i, :o, :o])
        k = s.k
        ZOt = s.ZT[Oc]                                              # Z_O^T (o, n + 1)
        s.u += st.wO[i, :o] @ ZOt
        s.u[Nd] = st.uN[i, :nn]
        Knn_inv = np.linalg.inv(st.Knn[i, :nn, :nn]) if nn else np.zeros((0, 0))
        if o:
            Qt = solve_triangular(L, ZOt, lower=True)               # Q^T, Q = Z_O L^-T
            Zk = s.ZT[:k]
            Zk -= (Qt[:, s.U[:k]].T @ (np.eye(o) - Minv)) @ Qt     # H E_U, H: K^-1 on the old DOFs after
            LX = L.T @ Xk.T                                         # (o, nn)
            new = -(LX.T @ Minv) @ Qt
            Nn = Knn_inv + LX.T @ Minv @ LX
        else:
            new = np.zeros((nn, s.n + 1))
            Nn = Knn_inv
        if nn:
            s.ZT[:k, Nd] = -s.ZT[:k, Od] @ Xk.T
            new[:, Nd] = Nn
            s.append(Nd, new)
        s.built = key
        s.age += 1
        return s


class _State:
    """K(built)^-1 on some DOFs: u = K^-1 f (entry n: 0), and the columns Z = K^-1 E_U[:k] as the rows
    ``ZT[:k]`` of a buffer whose last row (``cap``) and column (n) stay 0; ``col``: DOF -> row of
    ``ZT`` (``cap``: none); ``age``: updates since factored."""

    def __init__(self, built: frozenset, n: int, cap: int) -> None:
        self.built, self.n, self.cap, self.k, self.age = built, n, cap, 0, 0
        self.u = np.zeros(n + 1)
        self.ZT = np.zeros((cap + 1, n + 1))
        self.U = np.zeros(cap, dtype=np.int64)
        self.col = np.full(n + 1, cap, dtype=np.int64)

    def append(self, dofs: np.ndarray, rows: np.ndarray) -> None:
        """Add the columns of Z (as rows of n or n + 1 entries) for DOFs not held yet."""
        k, m = self.k, len(dofs)
        if k + m > self.cap:
            cap = 2 * (k + m)
            ZT = np.zeros((cap + 1, self.n + 1))
            ZT[:k] = self.ZT[:k]
            U = np.zeros(cap, dtype=np.int64)
            U[:k] = self.U[:k]
            self.col[self.col == self.cap] = cap
            self.ZT, self.U, self.cap = ZT, U, cap
        self.ZT[k:k + m, :rows.shape[1]] = rows
        self.U[k:k + m] = dofs
        self.col[dofs] = np.arange(k, k + m)
        self.k = k + m

    def keep(self, dofs: np.ndarray) -> None:
        """Keep only the columns of ``dofs`` (all held)."""
        idx = self.col[dofs]
        self.ZT[:len(dofs)] = self.ZT[idx]
        self.ZT[len(dofs):self.k] = 0.0
        self.col[self.U[:self.k]] = self.cap
        self.U[:len(dofs)] = dofs
        self.col[dofs] = np.arange(len(dofs))
        self.k = len(dofs)


@dataclass
class _Step:
    """What one call computed per decided candidate (batch row ``index[c]``), for ``_advance``."""

    built: frozenset
    index: dict
    to: np.ndarray
    tn: np.ndarray
    gO: np.ndarray
    gN: np.ndarray
    gcol: np.ndarray
    L: np.ndarray
    M: np.ndarray
    Xk: np.ndarray
    Knn: np.ndarray
    wO: np.ndarray
    uN: np.ndarray
