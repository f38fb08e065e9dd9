"""Newton-Euler dynamics of the particles: velocity Verlet (half steps around one vectorised
force evaluation), mass-proportional damping for quasi-static relaxation, the critical step
of the stiffest mode and a guard that refuses steps above it. The force kernel and the
Verlet updates run compiled (Numba) or in numpy, as kernels.choose decides; a truss set
(truss.py: axial springs only) has no rotations."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kernels
from .beams import BeamSet, beam_forces, stiffness_matrix
from .beams3d import BeamSet3, beam_forces3, stiffness_fd
from .truss import TrussSet, truss_forces, truss_stiffness


def forces(b, x, theta, rest, kernel: str | None = None):
    """(forces, moments, energy) of a 2D or 3D beam set (moments None for a truss set), by
    the numpy or the compiled kernel (``kernel``: see kernels.choose)."""
    if kernels.choose(kernel) == "numba":
        return _compiled_forces(b, x, theta, rest)
    return _numpy_forces(b, x, theta, rest)


def _numpy_forces(b, x, theta, rest):
    if isinstance(b, TrussSet):
        F, energy = truss_forces(b, x, rest)
        return F, None, energy
    return (beam_forces3 if isinstance(b, BeamSet3) else beam_forces)(b, x, theta, rest)


def _float(a, nb):
    return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), (nb,) + np.shape(a)[1:]))


def _compiled_args(b):
    """Contiguous int64/float64 copies of the set's arrays for the compiled kernels, cached on
    the set and renewed when one of its arrays is replaced."""
    if isinstance(b, TrussSet):
        src = (b.i, b.j, b.ka)
    elif isinstance(b, BeamSet3):
        src = (b.i, b.j, b.n0, b.ka, b.kb, b.kc, b.kt)
    else:
        src = (b.i, b.j, b.d0, b.ka, b.kb, b.kc)
    cached = getattr(b, "_compiled", None)
    if cached is None or any(a is not c for a, c in zip(src, cached[0])):
        nb = len(b.i)
        args = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in src[:2]) + tuple(
            _float(a, nb) for a in src[2:]
        )
        b._compiled = cached = (src, args)
    return cached[1]


def _compiled_forces(b, x, theta, rest):
    mod = kernels.compiled()
    args = _compiled_args(b)
    x = np.ascontiguousarray(x, dtype=np.float64)
    rest = _float(rest, len(b.i))
    if isinstance(b, TrussSet):
        F, energy = (mod.truss_forces3 if b.dim == 3 else mod.truss_forces2)(*args, x, rest)
        return F, None, energy
    theta = np.ascontiguousarray(theta, dtype=np.float64)
    kern = mod.beam_forces3 if isinstance(b, BeamSet3) else mod.beam_forces2
    return kern(*args, x, theta, rest)


def _columns(a):
    """(n, k) view of a per-particle array: (n,) as (n, 1), updated in place through it."""
    return a[:, None] if a.ndim == 1 else a


class UnstableStep(ValueError):
    """A time step above the explicit critical step."""


@dataclass
class State:
    x: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    w: np.ndarray
    F: np.ndarray = field(default=None)
    M: np.ndarray = field(default=None)
    energy: float = 0.0


def critical_step(
    b: BeamSet, x0: np.ndarray, mass: np.ndarray, inertia: np.ndarray, fixed: np.ndarray | None = None
) -> float:
    """2 / omega_max of the linearised lattice (Lanczos on M^-1/2 K M^-1/2)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    if isinstance(b, TrussSet):
        K = truss_stiffness(b, x0)
        m = np.repeat(mass, b.dim)
    elif isinstance(b, BeamSet3):
        K = stiffness_fd(b, x0)
        K = 0.5 * (K + K.T)
        m = np.column_stack([mass, mass, mass, inertia, inertia, inertia]).ravel()
    else:
        K = stiffness_matrix(b, x0)
        m = np.column_stack([mass, mass, inertia]).ravel()
    s = sp.diags(1.0 / np.sqrt(m))
    A = s @ K @ s
    try:
        # a fixed start vector: ARPACK's own is random, so repeated runs in one process
        # differed in the last bit of the critical step (not ones: near a rigid motion, it
        # holds little of the top mode)
        v0 = np.random.default_rng(0).standard_normal(A.shape[0])
        lam = float(spla.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-6, v0=v0)[0])
    except Exception:  # Gershgorin: a safe upper bound
        lam = float(np.abs(A).sum(axis=1).max())
    return 2.0 / np.sqrt(lam)


@dataclass
class Integrator:
    beams: BeamSet
    mass: np.ndarray
    inertia: np.ndarray
    dt: float
    dt_crit: float
    damping: float = 0.0  # gamma, 1/s (velocity decays as exp(-gamma t))
    fix_x: np.ndarray = None  # particles with u_x = 0
    fix_y: np.ndarray = None
    fix_theta: np.ndarray = None
    fix_z: np.ndarray = None
    kernel: str | None = None  # "auto", "numpy" or "numba" (kernels.choose), resolved here

    def __post_init__(self):
        if not (0 < self.dt <= self.dt_crit):
            raise UnstableStep(
                f"discrete.dt_factor: the mechanical step {self.dt:.3e} s is above the "
                f"critical step {self.dt_crit:.3e} s of the stiffest beam mode; allowed: "
                "0 < dt_factor < 1"
            )
        self.kernel = kernels.choose(self.kernel)
        self._rot = not isinstance(self.beams, TrussSet)  # a truss has no rotations
        self._free = None

    def _constrain(self, a, alpha):
        for axis, fix in enumerate((self.fix_x, self.fix_y, self.fix_z)):
            if fix is not None:
                a[fix, axis] = 0.0
        if self.fix_theta is not None and alpha is not None:
            alpha[self.fix_theta] = 0.0

    def _alpha(self, M):
        return M / (self.inertia if M.ndim == 1 else self.inertia[:, None])

    def start(self, st: State, rest: np.ndarray) -> State:
        st.F, st.M, st.energy = forces(self.beams, st.x, st.theta, rest, self.kernel)
        return st

    def step(self, st: State, rest: np.ndarray) -> State:
        """One velocity-Verlet step; damping applied as an exact exponential decay."""
        if self.kernel == "numba":
            return self._step_compiled(st, rest)
        h = self.dt
        rot = self._rot
        a = st.F / self.mass[:, None]
        alpha = self._alpha(st.M) if rot else None
        self._constrain(a, alpha)
        st.v += 0.5 * h * a
        if rot:
            st.w += 0.5 * h * alpha
        if self.damping:
            decay = np.exp(-self.damping * h)
            st.v *= decay
            if rot:
                st.w *= decay
        st.x += h * st.v
        if rot:
            st.theta += h * st.w
        st.F, st.M, st.energy = _numpy_forces(self.beams, st.x, st.theta, rest)
        a = st.F / self.mass[:, None]
        alpha = self._alpha(st.M) if rot else None
        self._constrain(a, alpha)
        st.v += 0.5 * h * a
        if rot:
            st.w += 0.5 * h * alpha
        return st

    def _free_masks(self, st: State):
        """(translational, rotational) masks, 1 where a component is free and 0 where it is
        fixed, and the inverse masses and inertias (cached)."""
        if self._free is None or self._free[0].shape != st.v.shape:
            fv = np.ones(st.v.shape)
            for axis, fix in enumerate((self.fix_x, self.fix_y, self.fix_z)):
                if fix is not None:
                    fv[fix, axis] = 0.0
            fw = np.ones((len(st.w), 1) if st.w.ndim == 1 else st.w.shape)
            if self.fix_theta is not None:
                fw[self.fix_theta] = 0.0
            inv_i = 1.0 / self.inertia if self._rot else None
            self._free = (fv, fw, 1.0 / self.mass, inv_i)
        return self._free

    def _step_compiled(self, st: State, rest: np.ndarray) -> State:
        """The numpy step's arithmetic, fused: kick and drift in one compiled pass, the
        compiled force kernel, then the closing kick."""
        mod = kernels.compiled()
        h = self.dt
        decay = float(np.exp(-self.damping * h)) if self.damping else 1.0
        fv, fw, inv_m, inv_i = self._free_masks(st)
        col = _columns
        mod.kick_drift(st.v, st.F, st.x, inv_m, fv, 0.5 * h, decay, h)
        if self._rot:
            mod.kick_drift(col(st.w), col(st.M), col(st.theta), inv_i, fw, 0.5 * h, decay, h)
        st.F, st.M, st.energy = _compiled_forces(self.beams, st.x, st.theta, rest)
        mod.kick(st.v, st.F, inv_m, fv, 0.5 * h, 1.0)
        if self._rot:
            mod.kick(col(st.w), col(st.M), inv_i, fw, 0.5 * h, 1.0)
        return st

    def kinetic(self, st: State) -> float:
        if not self._rot:
            return 0.5 * float(np.dot(self.mass, np.sum(st.v**2, axis=1)))
        w2 = st.w**2 if st.w.ndim == 1 else np.sum(st.w**2, axis=1)
        return 0.5 * float(np.dot(self.mass, np.sum(st.v**2, axis=1)) + np.dot(self.inertia, w2))

    def relax(self, st: State, rest: np.ndarray, force_tol: float, max_steps: int) -> tuple[State, int]:
        """Damped steps until the largest residual force per particle is below force_tol."""
        for k in range(1, max_steps + 1):
            st = self.step(st, rest)
            if k % 20 == 0:
                F = st.F.copy()
                for axis, fix in enumerate((self.fix_x, self.fix_y, self.fix_z)):
                    if fix is not None:
                        F[fix, axis] = 0.0
                if np.abs(F).max() < force_tol:
                    return st, k
            if not np.all(np.isfinite(st.x)):
                raise UnstableStep(
                    "discrete element: positions became non-finite (step above the critical step?)"
                )
        return st, max_steps
