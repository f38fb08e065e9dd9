"""Newton-Euler dynamics of the particles: velocity Verlet (half steps around one vectorised
force evaluation), mass-proportional damping for quasi-static relaxation, the critical step
of the stiffest mode and a guard that refuses steps above it."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .beams import BeamSet, beam_forces, stiffness_matrix
from .beams3d import BeamSet3, beam_forces3, stiffness_fd


def forces(b, x, theta, rest):
    """(forces, moments, energy) of a 2D or 3D beam set."""
    return (beam_forces3 if isinstance(b, BeamSet3) else beam_forces)(b, x, theta, rest)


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


def critical_step(b: BeamSet, x0: np.ndarray, mass: np.ndarray, inertia: np.ndarray,
                  fixed: np.ndarray | None = None) -> float:
    """2 / omega_max of the linearised lattice (Lanczos on M^-1/2 K M^-1/2)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    if isinstance(b, BeamSet3):
        K = stiffness_fd(b, x0)
        K = 0.5 * (K + K.T)
        m = np.column_stack([mass, mass, mass, inertia, inertia, inertia]).ravel()
    else:
        K = stiffness_matrix(b, x0)
        m = np.column_stack([mass, mass, inertia]).ravel()
    s = sp.diags(1.0 / np.sqrt(m))
    A = s @ K @ s
    try:
        lam = float(spla.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])
    except Exception:   # Gershgorin: a safe upper bound
        lam = float(np.abs(A).sum(axis=1).max())
    return 2.0 / np.sqrt(lam)


@dataclass
class Integrator:
    beams: BeamSet
    mass: np.ndarray
    inertia: np.ndarray
    dt: float
    dt_crit: float
    damping: float = 0.0            # gamma, 1/s (velocity decays as exp(-gamma t))
    fix_x: np.ndarray = None        # particles with u_x = 0
    fix_y: np.ndarray = None
    fix_theta: np.ndarray = None
    fix_z: np.ndarray = None

    def __post_init__(self):
        if not (0 < self.dt <= self.dt_crit):
            raise UnstableStep(f"discrete.dt_factor: the mechanical step {self.dt:.3e} s is above the "
                               f"critical step {self.dt_crit:.3e} s of the stiffest beam mode; allowed: "
                               "0 < dt_factor < 1")

    def _constrain(self, a, alpha):
        for axis, fix in enumerate((self.fix_x, self.fix_y, self.fix_z)):
            if fix is not None:
                a[fix, axis] = 0.0
        if self.fix_theta is not None:
            alpha[self.fix_theta] = 0.0

    def _alpha(self, M):
        return M / (self.inertia if M.ndim == 1 else self.inertia[:, None])

    def start(self, st: State, rest: np.ndarray) -> State:
        st.F, st.M, st.energy = forces(self.beams, st.x, st.theta, rest)
        return st

    def step(self, st: State, rest: np.ndarray) -> State:
        """One velocity-Verlet step; damping applied as an exact exponential decay."""
        h = self.dt
        a = st.F / self.mass[:, None]
        alpha = self._alpha(st.M)
        self._constrain(a, alpha)
        st.v += 0.5 * h * a
        st.w += 0.5 * h * alpha
        if self.damping:
            decay = np.exp(-self.damping * h)
            st.v *= decay
            st.w *= decay
        st.x += h * st.v
        st.theta += h * st.w
        st.F, st.M, st.energy = forces(self.beams, st.x, st.theta, rest)
        a = st.F / self.mass[:, None]
        alpha = self._alpha(st.M)
        self._constrain(a, alpha)
        st.v += 0.5 * h * a
        st.w += 0.5 * h * alpha
        return st

    def kinetic(self, st: State) -> float:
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
                raise UnstableStep("discrete element: positions became non-finite (step above "
                                   "the critical step?)")
        return st, max_steps
