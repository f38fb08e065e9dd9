"""A dG(1) slab Jacobian preconditioned through its time structure: one spatial LU.

On a slab the nodal dG(q) unknowns U_0..U_q (Radau nodes tau_k, weights w_k, ``dg_time``)
enter the residual as mass terms m(U_k), combined over the copies, and spatial terms
dt w_i F(U_i) at each node. On the rows with a mass term (the ions) the slab Jacobian is
therefore

    J = (A_t (x) I) blockdiag(M_k) + dt blockdiag(w_i K_i),   A_t[i, k] = d_i1 d_k1 - w_k l_i'(tau_k)

(M_k = dm/dU, K_i = dF/dU at the copies' states). The rows without one (Poisson, the
momentum balance, Dirichlet rows: zero rows of J_01) hold G(U_i) at each node without the
weight w_i; their residuals are weighted by w_i / w_1 before the transform, which gives them
the same form. Freezing the states at the slab end
(M_k, K_i -> M, K) gives J~ = (W V (x) I)(R (x) M + dt I (x) K)(V^-1 (x) I), where
T = W^-1 A_t = V R V^-1 and R = [[a, b], [-b, a]] is the real form of T's complex eigenvalue
pair a +- ib (2 +- i sqrt 2 for dG(1): Radau IIA). The middle factor is a complex system of
one spatial size written in real form, [[A, B], [-B, A]] with A = a M + dt K, B = b M; it is
solved by PRESB (Axelsson, Neytcheva and Ahmad, Numer. Algorithms 2014) with two solves of
S = (a + b) M + dt K. For symmetric A positive definite and B semidefinite the eigenvalues
lie in [1/2, 1] whatever h and dt (tests/test_kronecker.py checks it on such a matrix); the
drift and the charge coupling make A nonsymmetric here, so the bound is a guide, not a
guarantee. GMRES around it on the true J accounts for both approximations.

The matrices come from the assembled slab Jacobian itself: J_01 = A_t[0, 1] M_1 and
J_11 = A_t[1, 1] M_1 + dt w_1 K_1, so S = J_11 / w_1 + ((a + b) - A_t[1, 1] / w_1) J_01 / A_t[0, 1]
(one blocked space: every copy pair has the same sparsity). One factorisation of S costs a
fraction of the slab's (in 3D ~1/8 of the flops and ~1/4 of the factor entries), each
GMRES iteration two triangular solves of S.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from ..stepping.dg_time import Slab


def time_transform(sl: Slab) -> dict:
    """The 2x2 temporal data of dG(1): A_t, weights, V (T = W^-1 A_t = V R V^-1), a, b."""
    if sl.q != 1:
        raise ValueError("the Kronecker slab preconditioner is for dG(1)")
    n = sl.q + 1
    w, dl = sl.weights, sl.derivative
    At = np.array([[(i == n - 1) * (k == n - 1) - w[k] * dl[i, k] for k in range(n)] for i in range(n)])
    T = At / w[:, None]
    lam, vec = np.linalg.eig(T)
    j = int(np.argmax(lam.imag))  # a + ib, b > 0
    a, b = lam[j].real, lam[j].imag
    # T v = (a + ib) v, v = p + iq: T p = a p - b q, T q = b p + a q, so T [p, q] = [p, q] R
    # with R = [[a, b], [-b, a]]
    V = np.column_stack([vec[:, j].real, vec[:, j].imag])
    return {"At": At, "w": w, "V": V, "Vinv": np.linalg.inv(V), "a": a, "b": b}


# The chemo-electric level's spatial LU in MUMPS's block low-rank factors (ICNTL(35) = 2) to
# 1e-6: GMRES corrects them. 3D paper case to steady state on 2 ranks: 758 -> 568 s, Krylov
# mean 4.3 -> 4.7 (max 6 both); 1e-5: 540 s but max 13; 1e-4: max 11; 1e-3: failed solves.
# No effect in 2D (fronts too small to compress). Not for the chemo-electro-mechanical
# level: its 3D paper case's first two slabs took more than 21 min with them, against 10
# min without. Defaults below [numerics.petsc]; other factor packages ignore them.
BLR_OPTIONS = {"mat_mumps_icntl_35": 2, "mat_mumps_cntl_7": 1e-6}


class KroneckerPC:
    """PETSc python PC of a dG(1) slab Jacobian (module docstring). ``sets``: the index sets
    of copy 0 and copy 1 (owned dofs, node order); ``package``: the LU factor package of S
    (options under the outer PC's prefix, so mat_mumps_* reach it)."""

    def __init__(self, sets, nf: int, sl: Slab, package: str = "mumps"):
        self.sets = sets
        self.nf = nf
        self.t = time_transform(sl)
        self.package = package
        self.J01 = self.S = self.inner = None
        self.work = []
        self.factorisations = 0

    def setUp(self, pc):
        J, _ = pc.getOperators()
        i0, i1 = self.sets
        t = self.t
        At, w, a, b = t["At"], t["w"], t["a"], t["b"]
        if self.S is None:
            self.J01 = J.createSubMatrix(i0, i1)
            self.S = J.createSubMatrix(i1, i1)
            self.inner = PETSc.PC().create(pc.comm)
            self.inner.setOptionsPrefix(pc.getOptionsPrefix())
            self.inner.setType(PETSc.PC.Type.LU)
            self.inner.setFactorSolverType(self.package)
        else:
            J.createSubMatrix(i0, i1, submat=self.J01)
            J.createSubMatrix(i1, i1, submat=self.S)
        self.S.scale(1.0 / w[1])
        same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
        self.S.axpy(((a + b) - At[1, 1] / w[1]) / At[0, 1], self.J01, same)
        self.inner.setOperators(self.S, self.S)
        self.inner.setUp()
        self.factorisations += 1
        if not self.work:  # the first set-up: what does not change between Jacobians
            self.work = [self.S.createVecRight() for _ in range(4)]
            self.scale_B = b / At[0, 1]  # B = b M_1 = scale_B J_01
            # rows without a mass term (the same in every Jacobian of the slab's forms):
            # weight w_i / w_1 in copy i (module docstring)
            rows = self.J01.findZeroRows().getIndices() - self.J01.getOwnershipRange()[0]
            weights = np.ones((self.S.getLocalSize()[0], 2))
            weights[rows, 0] = w[0] / w[1]
            self.row_weights = weights.reshape(-1, self.nf, 2).transpose(0, 2, 1)  # (node, copy, field)

    def apply(self, pc, x, y):
        """y = J~^-1 x: the copies are interleaved per node in the local arrays (node, copy,
        field), the spatial vectors are (node, field); no communication but S's solves."""
        t = self.t
        f, g, h, u = self.work
        tmp = f  # f is no longer needed once h is
        nf = self.nf
        X = x.getArray(readonly=True).reshape(-1, 2, nf) * self.row_weights
        Z = np.einsum("ji,nif->jnf", t["Vinv"] / t["w"][None, :], X)  # V^-1 W^-1 r
        # PRESB on [[A, -B], [B, A]] [y0, -y1] = [z0, -z1]:
        # h = S^-1 (f + g); y1' = S^-1 (g - B h); y0 = h - y1'; y1 = -y1'
        f.setArray((Z[0] - Z[1]).ravel())
        self.inner.apply(f, h)
        g.setArray((-Z[1]).ravel())
        self.J01.mult(h, tmp)
        g.axpy(-self.scale_B, tmp)
        self.inner.apply(g, u)
        y0 = (h.getArray(readonly=True) - u.getArray(readonly=True)).reshape(-1, nf)
        y1 = -u.getArray(readonly=True).reshape(-1, nf)
        V = t["V"]
        Y = np.stack([V[i, 0] * y0 + V[i, 1] * y1 for i in range(2)], axis=1)  # x = V y
        y.setArray(Y.ravel())

    def destroy(self, pc):
        for obj in [self.J01, self.S, self.inner, *self.work, *self.sets]:
            if obj is not None:
                obj.destroy()
        self.J01 = self.S = self.inner = None
        self.work, self.sets = [], []
