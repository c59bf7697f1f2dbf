"""cram against the peers a Python user would reach for, measured in one process: plain NumPy,
a Numba port of the same scheme-E step, and MuJoCo for the plant.

    pip install '.[bench]' && python benches/compare.py [--quick]

1. The plant: Spong's elastic-joint two-link arm (Table I) with RK4 at h = 1 ms.
   - cram: `ElasticArm.simulate` (the whole run in Rust);
   - NumPy: `np_derivative` / `np_rk4` below, a readable transcription of
     `crates/cram-core/src/plant/elastic.rs` and `plant/chain.rs`;
   - MuJoCo: link hinges and rotor hinges coupled by fixed tendons with the joint stiffness
     and damping (`cram.mujoco`), `integrator="RK4"`, stepped from Python and by `rollout`.
   NumPy and MuJoCo must agree with cram on a 2 s open-loop run to 1e-9 (max over every state
   component and step) before any time is compared.
2. The scheme-E control step (controller plus plant): cram's whole paper trial (7.5 s) divided
   by its steps, against `NpSchemeE` below, a readable NumPy transcription of
   `controller/elastic.rs` and `network/` (5 CRAM evaluations, 5 updates, one RK4 step), and
   against its Numba port (`numba_closed_loop`), which must agree with the NumPy one to 1e-9
   before it is timed.
3. The plant of a real robot: the Franka Panda of `example-robot-data` (7 joints, spatial chain
   from its URDF) with an elastic transmission per joint, RK4 at h = 1 ms:
   - cram: `cram.robots.UrdfArm.simulate` (CRBA, RNEA and a Cholesky solve in Rust);
   - MuJoCo: the same URDF compiled by MuJoCo with a rotor hinge and a spring tendon per joint
     (`cram.mujoco.MujocoArm.from_urdf`), `mj_step` from Python and `rollout`;
   - Pinocchio: its ABA for the link accelerations inside an RK4 written in Python (the way a
     Python user would integrate Pinocchio's dynamics).
   Both must agree with cram on a 2 s open-loop run to 1e-9 relative before they are timed.
Every ratio is measured in this run. A peer that is not installed is skipped.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np

import cram
from cram.mujoco import MujocoArm

# Table I of the paper (the defaults of `ElasticArmConfig`).
LINK_MASSES = np.array([1.0, 1.0])
TIP_MASSES = np.array([2.0, 1.0])
LENGTHS = np.array([1.0, 1.0])
MOTOR_INERTIAS = np.array([0.4, 0.2])
STIFFNESS = np.array([10.0, 5.0])
DAMPING = np.array([0.00627658, 0.002175])
H = 1e-3


def median_time(f, repeats: int) -> float:
    """Median wall time of `f()` over `repeats` calls, in seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# --------------------------------------------------------------------------------------------
# The plant in NumPy (plant/chain.rs, plant/elastic.rs). State x = (θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2).

# Inertia coefficients of two uniform rods with tip masses, relative joint angles.
_OUTBOARD = np.array([LINK_MASSES[1] + TIP_MASSES[1], 0.0])
_MOMENT = LINK_MASSES * LENGTHS / 2 + TIP_MASSES * LENGTHS + LENGTHS * _OUTBOARD
B11 = LINK_MASSES[0] * LENGTHS[0] ** 2 / 3 + (TIP_MASSES[0] + _OUTBOARD[0]) * LENGTHS[0] ** 2
B22 = LINK_MASSES[1] * LENGTHS[1] ** 2 / 3 + TIP_MASSES[1] * LENGTHS[1] ** 2
B12 = LENGTHS[0] * _MOMENT[1]


def np_derivative(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    theta, theta_dot, phi, phi_dot = x[0:2], x[2:4], x[4:6], x[6:8]
    c2, s2 = math.cos(theta[1]), math.sin(theta[1])
    m = np.array([[B11 + B22 + 2 * B12 * c2, B22 + B12 * c2], [B22 + B12 * c2, B22]])
    w1, w2 = theta_dot
    bias = B12 * s2 * np.array([-(2 * w1 * w2 + w2 * w2), w1 * w1])
    spring = STIFFNESS * (theta - phi) + DAMPING * (theta_dot - phi_dot)
    theta_ddot = np.linalg.solve(m, -(bias + spring))
    phi_ddot = (u + spring) / MOTOR_INERTIAS
    return np.concatenate([theta_dot, theta_ddot, phi_dot, phi_ddot])


def np_rk4(x: np.ndarray, u: np.ndarray, h: float = H) -> np.ndarray:
    k1 = np_derivative(x, u)
    k2 = np_derivative(x + 0.5 * h * k1, u)
    k3 = np_derivative(x + 0.5 * h * k2, u)
    k4 = np_derivative(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def np_simulate(x0: np.ndarray, torques: np.ndarray) -> np.ndarray:
    out = np.empty((len(torques) + 1, 8))
    out[0] = x = x0
    for k, u in enumerate(torques):
        x = np_rk4(x, u)
        out[k + 1] = x
    return out


def mj_run(mj: MujocoArm, torques: np.ndarray) -> None:
    """Timing loop over the MuJoCo arm: mj_step only (state read-out left out)."""
    step = mj._mj.mj_step
    f, d2, d3, m, d = mj.data.qfrc_applied, mj.dof[2], mj.dof[3], mj.model, mj.data
    for u0, u1 in torques:
        f[d2] = u0
        f[d3] = u1
        step(m, d)


# --------------------------------------------------------------------------------------------
# The scheme-E control step in NumPy (controller/elastic.rs, network/).


class NpCram:
    """CRAM network: 25 layers with uniform offsets j/L, spline cells (95) times an RBF over
    the state (96), normalised; cells stored sparsely in a dict keyed by (layer, coords)."""

    def __init__(self, state_dim: int, cell_sizes, layers: int = 25, sigma: float = 0.1, outputs: int = 2):
        self.cell_sizes = np.asarray(cell_sizes, dtype=float)
        self.layers = layers
        self.offsets = np.repeat((np.arange(layers) / layers)[:, None], len(cell_sizes), axis=1)
        self.inv_two_sigma2 = 1.0 / (2 * sigma * sigma)
        self.keys: dict[tuple, int] = {}
        self.weights = np.zeros((4096, outputs))
        self.centres = np.zeros((4096, state_dim))

    def new_site(self) -> dict:
        return {
            "previous": np.full(self.layers, -1),
            "cells": np.zeros(self.layers, dtype=int),
            "basis": None,
        }

    def _cell(self, layer: int, coords: np.ndarray, state: np.ndarray) -> int:
        key = (layer, *coords.tolist())
        cell = self.keys.get(key)
        if cell is None:
            cell = self.keys[key] = len(self.keys)
            if cell == len(self.weights):
                self.weights = np.concatenate([self.weights, np.zeros_like(self.weights)])
                self.centres = np.concatenate([self.centres, np.zeros_like(self.centres)])
        return cell

    def evaluate(self, site: dict, index: np.ndarray, state: np.ndarray) -> None:
        s = index / self.cell_sizes + self.offsets
        k = np.floor(s)
        h = s - k
        spline = np.prod((h * (1 - h)) ** 2, axis=1)
        coords = k.astype(np.int64)
        cells = site["cells"]
        for j in range(self.layers):
            cells[j] = self._cell(j, coords[j], state)
        entered = cells != site["previous"]
        self.centres[cells[entered]] = state  # a cell entered at this site moves its centre
        d2 = np.sum((state - self.centres[cells]) ** 2, axis=1)
        live = spline > 0
        basis = None
        if live.any():
            f = spline * np.exp(-np.maximum((d2 - d2[live].min()) * self.inv_two_sigma2, 0.0))
            if f.sum() > 0:
                basis = f / f.sum()
        if basis is None:
            total = spline.sum()
            basis = spline / total if total > 0 else np.full(self.layers, 1.0 / self.layers)
        site["previous"] = cells.copy()
        site["basis"] = basis

    def output(self, site: dict) -> np.ndarray:
        return site["basis"] @ self.weights[site["cells"]]

    def update(self, site: dict, gradient: np.ndarray, leak: float, dt: float) -> None:
        cells = site["cells"]
        w = self.weights[cells]
        alpha = w.mean(axis=0) if leak != 0 else 0.0
        self.weights[cells] = w + dt * (site["basis"][:, None] * gradient - leak * (w - alpha))


def optimal_factor(zy: float, gamma: float) -> float:
    return 1.0 if zy > 0 else (zy / gamma + 1.0 if zy > -gamma else 0.0)


def robust(r_norm: float, z: np.ndarray, eps: float = 0.01) -> np.ndarray:
    return z * (r_norm / (np.linalg.norm(z) + eps))


class NpSchemeE:
    """Backstepping (85)–(88) with all four modifications (scheme E), Γ1, Γ2, Γ3 indexed by
    the desired (θ_d, θ̇_d, θ̈_d), Γ'1, Γ'3 by the actual (x1, x2, ẋ2)."""

    def __init__(self):
        sizes = [3.0, 3.0, 0.2, 0.2, 1.0, 1.0]
        self.nets = [NpCram(4, sizes), NpCram(6, sizes), NpCram(8, sizes)]
        self.sites = [n.new_site() for n in self.nets]
        self.actual_sites = [self.nets[0].new_site(), None, self.nets[2].new_site()]
        self.lam = self.g1 = self.g2 = self.g3 = 2.0
        self.beta, self.nu, self.eta, self.gamma = 1.0, 1.0, 1.0, 1e-6
        self.prev = None

    def control(self, x: np.ndarray, theta_d, theta_dot_d, theta_ddot_d, h: float = H) -> np.ndarray:
        theta, theta_dot, phi, phi_dot = x[0:2], x[2:4], x[4:6], x[6:8]
        index = np.concatenate([theta_d, theta_dot_d, theta_ddot_d])
        n1, n2, n3 = self.nets
        prev = self.prev
        r_prev = prev["r_norm"] if prev else [0.0, 0.0, 0.0]
        z1 = self.lam * (theta - theta_d) + (theta_dot - theta_dot_d)
        n1.evaluate(self.sites[0], index, x[:4])
        y1 = n1.output(self.sites[0])
        x3s = -y1 * optimal_factor(z1 @ y1, self.gamma) - robust(r_prev[0], z1) + theta - self.g1 * z1
        z2 = phi - x3s
        n2.evaluate(self.sites[1], index, x[:6])
        y2 = n2.output(self.sites[1])
        x4s = (
            -y2 * optimal_factor(z2 @ y2, self.gamma) - robust(r_prev[1], z2) + theta_dot - z1 - self.g2 * z2
        )
        z3 = phi_dot - x4s
        n3.evaluate(self.sites[2], index, x)
        y3 = n3.output(self.sites[2])
        u = -y3 * optimal_factor(z3 @ y3, self.gamma) - robust(r_prev[2], z3) - z2 - self.g3 * z3
        r = [np.zeros(2)] * 3
        if prev:
            actual = np.concatenate([theta, theta_dot, (theta_dot - prev["theta_dot"]) / h])
            n1.evaluate(self.actual_sites[0], actual, x[:4])
            r[0] = (theta - phi) - n1.output(self.actual_sites[0])
            r[1] = (theta_dot - (x3s - prev["x3s"]) / h) - y2
            n3.evaluate(self.actual_sites[2], actual, x)
            r[2] = -prev["u"] - n3.output(self.actual_sites[2])
        for i, z in enumerate((z1, z2, z3)):
            zn = np.linalg.norm(z)
            leak, online = self.beta * self.nu * zn, self.beta * self.eta * zn
            gradient = z * self.beta
            if prev and i == 1:
                gradient = gradient + r[1] * online
            self.nets[i].update(self.sites[i], gradient, leak, h)
            if prev and i != 1:
                self.nets[i].update(self.actual_sites[i], r[i] * online, leak, h)
        self.prev = {
            "theta_dot": theta_dot.copy(),
            "x3s": x3s,
            "u": u,
            "r_norm": [np.linalg.norm(v) for v in r],
        }
        return u


def np_closed_loop(steps: int) -> tuple[float, float, np.ndarray]:
    """NumPy scheme E tracking a smooth trajectory from rest: seconds per step, final error,
    final state."""
    ctrl = NpSchemeE()
    x = np.zeros(8)
    x[1] = x[5] = 1.2
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * H
        a = 1 - math.cos(t)  # starts at rest
        theta_d = np.array([0.3 * a, 1.2 + 0.2 * a])
        theta_dot_d = np.array([0.3 * math.sin(t), 0.2 * math.sin(t)])
        theta_ddot_d = np.array([0.3 * math.cos(t), 0.2 * math.cos(t)])
        u = ctrl.control(x, theta_d, theta_dot_d, theta_ddot_d)
        x = np_rk4(x, u)
    elapsed = (time.perf_counter() - t0) / steps
    return elapsed, float(np.abs(x[0:2] - theta_d).max()), x


# --------------------------------------------------------------------------------------------
# The same scheme-E step as `NpSchemeE`, ported to Numba: what a Python user would write to make
# it fast. Scalar loops compiled by LLVM, the cells in a typed dict keyed by (layer, coords),
# buffers allocated once. Compiled on first use (not timed).


def numba_closed_loop():
    """The Numba port as a function `(steps) -> (final state, tracking error)`, or None
    without Numba. Same algorithm and trajectory as `np_closed_loop`."""
    try:
        import numba
        from numba import njit, types
        from numba.typed import Dict
    except ImportError:
        return None
    key_type = types.UniTuple(types.int64, 7)
    layers, capacity = 25, 1 << 15

    @njit(cache=False)
    def evaluate(
        keys, count, centres, offsets, sizes, inv2s2, prev, prev_k, cells, basis, spline, d2, index, state
    ):
        n = state.shape[0]
        for j in range(layers):
            f = 1.0
            same = prev[j] >= 0
            k = prev_k[j]
            for i in range(6):
                s = index[i] / sizes[i] + offsets[j]
                fl = math.floor(s)
                h = s - fl
                g = h * (1 - h)
                f *= g * g
                same &= k[i] == np.int64(fl)
                k[i] = np.int64(fl)
            if same:  # the site's previous cell: no lookup
                cell = prev[j]
            else:
                key = (np.int64(j), k[0], k[1], k[2], k[3], k[4], k[5])
                cell = keys.get(key, -1)
                if cell < 0:
                    cell = count[0]
                    keys[key] = cell
                    count[0] += 1
            cells[j] = cell
            spline[j] = f
        d_min = math.inf
        for j in range(layers):
            c = cells[j]
            if c != prev[j]:  # a cell entered at this site moves its centre
                for m in range(n):
                    centres[c, m] = state[m]
            acc = 0.0
            for m in range(n):
                e = state[m] - centres[c, m]
                acc += e * e
            d2[j] = acc
            if spline[j] > 0 and acc < d_min:
                d_min = acc
        total = 0.0
        if d_min < math.inf:
            for j in range(layers):
                basis[j] = spline[j] * math.exp(-max((d2[j] - d_min) * inv2s2, 0.0))
                total += basis[j]
        if total > 0:
            for j in range(layers):
                basis[j] /= total
        else:
            total = 0.0
            for j in range(layers):
                total += spline[j]
            for j in range(layers):
                basis[j] = spline[j] / total if total > 0 else 1.0 / layers
        for j in range(layers):
            prev[j] = cells[j]

    @njit(cache=False)
    def output(weights, cells, basis, out):
        out[0] = out[1] = 0.0
        for j in range(layers):
            out[0] += basis[j] * weights[cells[j], 0]
            out[1] += basis[j] * weights[cells[j], 1]

    @njit(cache=False)
    def update(weights, cells, basis, gradient, leak, dt):
        alpha = np.zeros(2)
        if leak != 0:
            for j in range(layers):
                alpha += weights[cells[j]]
            alpha /= layers
        for j in range(layers):
            c = cells[j]
            for k in range(2):
                w = weights[c, k]
                weights[c, k] = w + dt * (basis[j] * gradient[k] - leak * (w - alpha[k]))

    @njit(cache=False)
    def dot2(a, b):  # (`a @ b` would need SciPy's BLAS)
        return a[0] * b[0] + a[1] * b[1]

    @njit(cache=False)
    def factor(zy, gamma):
        return 1.0 if zy > 0 else (zy / gamma + 1.0 if zy > -gamma else 0.0)

    @njit(cache=False)
    def derivative(x, u):
        c2, s2 = math.cos(x[1]), math.sin(x[1])
        m11, m12, m22 = B11 + B22 + 2 * B12 * c2, B22 + B12 * c2, B22
        w1, w2 = x[2], x[3]
        out = np.empty(8)
        sp0 = STIFFNESS[0] * (x[0] - x[4]) + DAMPING[0] * (x[2] - x[6])
        sp1 = STIFFNESS[1] * (x[1] - x[5]) + DAMPING[1] * (x[3] - x[7])
        b0 = -(B12 * s2 * -(2 * w1 * w2 + w2 * w2) + sp0)
        b1 = -(B12 * s2 * w1 * w1 + sp1)
        det = m11 * m22 - m12 * m12
        out[0], out[1] = x[2], x[3]
        out[2] = (m22 * b0 - m12 * b1) / det
        out[3] = (m11 * b1 - m12 * b0) / det
        out[4], out[5] = x[6], x[7]
        out[6] = (u[0] + sp0) / MOTOR_INERTIAS[0]
        out[7] = (u[1] + sp1) / MOTOR_INERTIAS[1]
        return out

    @njit(cache=False)
    def rk4(x, u):
        k1 = derivative(x, u)
        k2 = derivative(x + 0.5 * H * k1, u)
        k3 = derivative(x + 0.5 * H * k2, u)
        k4 = derivative(x + H * k3, u)
        return x + (H / 6) * (k1 + 2 * k2 + 2 * k3 + k4)

    @njit(cache=False)
    def closed_loop(steps, k1, k2, k3):
        sizes = np.array([3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
        offsets = np.arange(layers) / layers
        inv2s2 = 1.0 / (2 * 0.1 * 0.1)
        keys, counts = (k1, k2, k3), np.zeros(3, np.int64)
        dims = (4, 6, 8)
        centres = [np.zeros((capacity, dims[i])) for i in range(3)]
        weights = [np.zeros((capacity, 2)) for _ in range(3)]
        # Sites: the desired trajectory's (0, 1, 2) and the actual state's (3 over Γ1, 4 over Γ3).
        prev = np.full((5, layers), -1, np.int64)
        prev_k = np.zeros((5, layers, 6), np.int64)
        cells = np.zeros((5, layers), np.int64)
        basis = np.zeros((5, layers))
        spline, d2 = np.empty(layers), np.empty(layers)
        y, ya = np.empty((3, 2)), np.empty(2)
        lam = g1 = g2 = g3 = 2.0
        beta, nu, eta, gamma, eps = 1.0, 1.0, 1.0, 1e-6, 0.01
        x = np.zeros(8)
        x[1] = x[5] = 1.2
        have_prev = False
        theta_dot_prev, x3s_prev, u_prev = np.zeros(2), np.zeros(2), np.zeros(2)
        r_norm = np.zeros(3)
        r = np.zeros((3, 2))
        index, actual = np.empty(6), np.empty(6)
        theta_d = np.empty(2)
        for step in range(steps):
            t = step * H
            a = 1 - math.cos(t)
            theta_d[0], theta_d[1] = 0.3 * a, 1.2 + 0.2 * a
            index[0], index[1] = theta_d[0], theta_d[1]
            index[2], index[3] = 0.3 * math.sin(t), 0.2 * math.sin(t)
            index[4], index[5] = 0.3 * math.cos(t), 0.2 * math.cos(t)
            theta, theta_dot, phi, phi_dot = x[0:2], x[2:4], x[4:6], x[6:8]
            z1 = lam * (theta - theta_d) + (theta_dot - index[2:4])
            evaluate(
                keys[0],
                counts[0:1],
                centres[0],
                offsets,
                sizes,
                inv2s2,
                prev[0],
                prev_k[0],
                cells[0],
                basis[0],
                spline,
                d2,
                index,
                x[:4],
            )
            output(weights[0], cells[0], basis[0], y[0])
            zn = math.sqrt(dot2(z1, z1))
            x3s = -y[0] * factor(dot2(z1, y[0]), gamma) - z1 * (r_norm[0] / (zn + eps)) + theta - g1 * z1
            z2 = phi - x3s
            evaluate(
                keys[1],
                counts[1:2],
                centres[1],
                offsets,
                sizes,
                inv2s2,
                prev[1],
                prev_k[1],
                cells[1],
                basis[1],
                spline,
                d2,
                index,
                x[:6],
            )
            output(weights[1], cells[1], basis[1], y[1])
            zn = math.sqrt(dot2(z2, z2))
            x4s = (
                -y[1] * factor(dot2(z2, y[1]), gamma)
                - z2 * (r_norm[1] / (zn + eps))
                + theta_dot
                - z1
                - g2 * z2
            )
            z3 = phi_dot - x4s
            evaluate(
                keys[2],
                counts[2:3],
                centres[2],
                offsets,
                sizes,
                inv2s2,
                prev[2],
                prev_k[2],
                cells[2],
                basis[2],
                spline,
                d2,
                index,
                x,
            )
            output(weights[2], cells[2], basis[2], y[2])
            zn = math.sqrt(dot2(z3, z3))
            u = -y[2] * factor(dot2(z3, y[2]), gamma) - z3 * (r_norm[2] / (zn + eps)) - z2 - g3 * z3
            r[:] = 0.0
            if have_prev:
                actual[0:2], actual[2:4] = theta, theta_dot
                actual[4:6] = (theta_dot - theta_dot_prev) / H
                evaluate(
                    keys[0],
                    counts[0:1],
                    centres[0],
                    offsets,
                    sizes,
                    inv2s2,
                    prev[3],
                    prev_k[3],
                    cells[3],
                    basis[3],
                    spline,
                    d2,
                    actual,
                    x[:4],
                )
                output(weights[0], cells[3], basis[3], ya)
                r[0] = (theta - phi) - ya
                r[1] = (theta_dot - (x3s - x3s_prev) / H) - y[1]
                evaluate(
                    keys[2],
                    counts[2:3],
                    centres[2],
                    offsets,
                    sizes,
                    inv2s2,
                    prev[4],
                    prev_k[4],
                    cells[4],
                    basis[4],
                    spline,
                    d2,
                    actual,
                    x,
                )
                output(weights[2], cells[4], basis[4], ya)
                r[2] = -u_prev - ya
            zs = (z1, z2, z3)
            for i in range(3):
                z = zs[i]
                zn = math.sqrt(dot2(z, z))
                leak, online = beta * nu * zn, beta * eta * zn
                gradient = z * beta
                if have_prev and i == 1:
                    gradient = gradient + r[1] * online
                update(weights[i], cells[i], basis[i], gradient, leak, H)
                if have_prev and i != 1:
                    site = 3 if i == 0 else 4
                    update(weights[i], cells[site], basis[site], r[i] * online, leak, H)
            theta_dot_prev[:] = theta_dot
            x3s_prev[:] = x3s
            u_prev[:] = u
            for i in range(3):
                r_norm[i] = math.sqrt(dot2(r[i], r[i]))
            have_prev = True
            x = rk4(x, u)
        return x, np.abs(x[0:2] - theta_d).max()

    def run(steps: int):
        new = [Dict.empty(key_type=key_type, value_type=types.int64) for _ in range(3)]
        return closed_loop(steps, *new)

    run.version = numba.__version__  # type: ignore[attr-defined]
    return run


# --------------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    reps = 3 if args.quick else 7

    arm = cram.ElasticArm()
    steps = 2000  # 2 s at 1 ms
    t = np.arange(steps) * H
    torques = np.stack([1.5 * np.sin(3 * t) + 0.5, 0.8 * np.cos(2 * t)], axis=1)
    x0 = np.array([0.1, 1.2, 0.0, 0.0, 0.1, 1.2, 0.0, 0.0])

    ref = np.asarray(arm.simulate(x0, torques, H))
    npy = np_simulate(x0, torques)
    err_np = float(np.abs(npy - ref).max())
    print(f"plant, 2 s open loop: |NumPy - cram| max = {err_np:.2e}")
    if not err_np <= 1e-9:
        print("NumPy plant disagrees with cram: no timing", file=sys.stderr)
        return 1

    mj = None
    try:
        import mujoco

        mj = MujocoArm(arm.params(), H)
        err_mj = float(np.abs(mj.simulate(x0, torques) - ref).max())
        print(f"plant, 2 s open loop: |MuJoCo {mujoco.__version__} - cram| max = {err_mj:.2e}")
        if not err_mj <= 1e-9:
            print("MuJoCo plant disagrees with cram: MuJoCo not timed", file=sys.stderr)
            mj = None
    except ImportError as e:
        print(f"MuJoCo not available ({e}): skipped")

    # Plant step.
    t_cram = median_time(lambda: arm.simulate(x0, torques, H), reps * 5) / steps
    t_np = median_time(lambda: np_simulate(x0, torques), reps) / steps
    print()
    print(f"plant RK4 step (h = 1 ms), medians of {reps}+ runs of {steps} steps")
    print(f"  cram ElasticArm.simulate     {t_cram * 1e9:10.1f} ns/step")
    print(f"  NumPy                        {t_np * 1e9:10.1f} ns/step   ({t_np / t_cram:8.1f} x cram)")
    if mj is not None:

        def run_mj():
            mj.reset(x0)
            mj_run(mj, torques)

        t_mj = median_time(run_mj, reps) / steps
        print(f"  MuJoCo mj_step (Python loop) {t_mj * 1e9:10.1f} ns/step   ({t_mj / t_cram:8.1f} x cram)")
        try:
            from mujoco import rollout

            state0 = np.empty(mujoco.mj_stateSize(mj.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mj.reset(x0)
            mujoco.mj_getState(mj.model, mj.data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            qfrc = np.zeros((steps, mj.model.nv))
            qfrc[:, mj.dof[2]], qfrc[:, mj.dof[3]] = torques[:, 0], torques[:, 1]
            spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED

            def run_rollout():
                rollout.rollout(mj.model, mj.data, state0, qfrc, control_spec=spec)

            run_rollout()
            t_ro = median_time(run_rollout, reps) / steps
            print(
                f"  MuJoCo rollout (C++ loop)    {t_ro * 1e9:10.1f} ns/step   ({t_ro / t_cram:8.1f} x cram)"
            )
        except (ImportError, AttributeError, TypeError) as e:
            print(f"  MuJoCo rollout unavailable ({e})")

    # Control step: cram's whole trial / steps; NumPy closed loop.
    learner = cram.ExperimentConfig.paper("E").learner()
    learner.run_trial()  # first trial creates the cells
    trial_steps = learner.run_trial()[0]["steps"]
    t_trial = median_time(learner.run_trial, reps) / trial_steps
    np_steps = 300 if args.quick else 1000
    np_times = [np_closed_loop(np_steps) for _ in range(max(1, reps // 2))]
    t_npc = statistics.median(tt for tt, _, _ in np_times)
    print()
    print("scheme-E control step (5 CRAM evaluations, 5 updates, RK4), controller + plant")
    print(f"  cram paper trial / steps     {t_trial * 1e9:10.1f} ns/step   ({trial_steps} steps a trial)")
    print(f"  NumPy closed loop            {t_npc * 1e9:10.1f} ns/step   ({t_npc / t_trial:8.1f} x cram)")
    print(f"  (NumPy loop tracking error after {np_steps} steps: {np_times[0][1]:.2e} rad)")
    status = numba_section(learner, trial_steps, np_steps, np_times, reps)
    panda_section(reps)
    return status


def numba_section(learner, trial_steps: int, np_steps: int, np_times, reps: int) -> int:
    """The Numba port of the scheme-E step, timed against cram's trial in alternating rounds."""
    nb_run = numba_closed_loop()
    if nb_run is None:
        print("  Numba not available: skipped")
        return 0
    nb_run(10)  # compiles
    x_nb, _ = nb_run(np_steps)
    err_nb = float(np.abs(x_nb - np_times[0][2]).max())
    print(f"  |Numba - NumPy| final state after {np_steps} steps: {err_nb:.2e}")
    if not err_nb <= 1e-9:
        print("Numba port disagrees with the NumPy one: Numba not timed", file=sys.stderr)
        return 1
    # cram and Numba alternate, one trial's worth of steps each, so a slow phase of the machine
    # hits both alike: the ratio of each round, and their median.
    ratios, nb_times = [], []
    for _ in range(3 * reps):
        t0 = time.perf_counter()
        learner.run_trial()
        t1 = time.perf_counter()
        nb_run(trial_steps)
        t2 = time.perf_counter()
        nb_times.append((t2 - t1) / trial_steps)
        ratios.append((t2 - t1) / (t1 - t0))
    t_nb = statistics.median(nb_times)
    spread = f"rounds {min(ratios):.1f}-{max(ratios):.1f}"
    ratio = statistics.median(ratios)
    print(
        f"  Numba {nb_run.version:8} closed loop {t_nb * 1e9:10.1f} ns/step   ({ratio:8.1f} x cram, {spread})"
    )
    return 0


# Assumed harmonic-drive values for the Panda's elastic joints (the same as docs/arms.md).
PANDA_STIFFNESS, PANDA_MOTOR_INERTIA, PANDA_DAMPING = 1.0e4, 0.5, 2.0


def panda_section(reps: int) -> None:
    """The Panda's plant step: cram against MuJoCo's mj_step and an RK4 of Pinocchio's ABA."""
    print()
    try:
        from cram.robots import UrdfArm, example_robot

        path = example_robot("panda")
    except (ImportError, FileNotFoundError) as e:
        print(f"Panda: example-robot-data not available ({e}): skipped")
        return
    arm = UrdfArm.from_urdf(
        path, stiffness=PANDA_STIFFNESS, motor_inertia=PANDA_MOTOR_INERTIA, damping=PANDA_DAMPING
    )
    n, steps = arm.joints, 2000
    rng = np.random.default_rng(3)
    torques = 5.0 * np.sin(np.outer(np.arange(steps) * H, rng.uniform(1, 4, n)) + rng.uniform(0, 6, n))
    x0 = np.concatenate([rng.uniform(-1, 1, n), np.zeros(n), np.zeros(n), np.zeros(n)])
    x0[2 * n : 3 * n] = x0[:n]
    ref = np.asarray(arm.simulate(x0, torques, H))

    def rel(states: np.ndarray) -> float:
        return float((np.linalg.norm(states - ref, axis=1) / np.linalg.norm(ref, axis=1)).max())

    t_cram = median_time(lambda: arm.simulate(x0, torques, H), reps * 3) / steps
    rows = [("cram UrdfArm.simulate", t_cram)]
    try:
        import mujoco

        mj = MujocoArm.from_urdf(
            path, arm.joint_names, PANDA_STIFFNESS, PANDA_MOTOR_INERTIA, PANDA_DAMPING, period=H
        )
        err = rel(mj.simulate(x0, torques))
        print(f"Panda, 2 s open loop: |MuJoCo {mujoco.__version__} - cram| / |cram| max = {err:.2e}")
        if err <= 1e-9:
            rotors, f, step, m, d = mj.dof[n:], mj.data.qfrc_applied, mujoco.mj_step, mj.model, mj.data

            def run_mj():
                mj.reset(x0)
                for u in torques:
                    f[rotors] = u
                    step(m, d)

            rows.append(("MuJoCo mj_step (Python loop)", median_time(run_mj, reps) / steps))
            from mujoco import rollout

            state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mj.reset(x0)
            mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            qfrc = np.zeros((steps, m.nv))
            qfrc[:, rotors] = torques
            spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED

            def run_rollout():
                rollout.rollout(m, d, state0, qfrc, control_spec=spec)

            run_rollout()
            rows.append(("MuJoCo rollout (C++ loop)", median_time(run_rollout, reps) / steps))
        else:
            print("MuJoCo's Panda disagrees with cram: not timed", file=sys.stderr)
    except (ImportError, AttributeError, TypeError) as e:
        print(f"Panda: MuJoCo not available ({e}): skipped")
    try:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(str(path))
        locked = [
            model.getJointId(model.names[i])
            for i in range(1, model.njoints)
            if model.names[i] not in arm.joint_names
        ]
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
        data = model.createData()
        k, inv_j, dmp = PANDA_STIFFNESS, 1.0 / PANDA_MOTOR_INERTIA, PANDA_DAMPING

        def pin_deriv(x: np.ndarray, u: np.ndarray) -> np.ndarray:
            q, qd, phi, phid = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
            spring = k * (q - phi) + dmp * (qd - phid)
            qdd = pin.aba(model, data, q, qd, -spring)
            return np.concatenate([qd, qdd, phid, (u + spring) * inv_j])

        def pin_simulate() -> np.ndarray:
            out = np.empty((steps + 1, 4 * n))
            out[0] = x = x0
            for i, u in enumerate(torques):
                k1 = pin_deriv(x, u)
                k2 = pin_deriv(x + 0.5 * H * k1, u)
                k3 = pin_deriv(x + 0.5 * H * k2, u)
                k4 = pin_deriv(x + H * k3, u)
                x = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                out[i + 1] = x
            return out

        err = rel(pin_simulate())
        print(
            f"Panda, 2 s open loop: |Pinocchio {pin.__version__} ABA + RK4 - cram| / |cram| max = {err:.2e}"
        )
        if err <= 1e-9:
            rows.append(("Pinocchio ABA + RK4 (Python)", median_time(pin_simulate, reps) / steps))
        else:
            print("Pinocchio's Panda disagrees with cram: not timed", file=sys.stderr)
    except ImportError as e:
        print(f"Panda: Pinocchio not available ({e}): skipped")
    print(f"Panda plant RK4 step (7 elastic joints, h = 1 ms), medians of {reps}+ runs of {steps} steps")
    for label, t in rows:
        ratio = "" if label.startswith("cram") else f"   ({t / t_cram:8.1f} x cram)"
        print(f"  {label:28} {t * 1e9:10.1f} ns/step{ratio}")


if __name__ == "__main__":
    sys.exit(main())
