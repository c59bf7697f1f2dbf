"""The peers of `benches/compare.py`, written as a Python user would write them: the paper's
two-link elastic arm (Table I) and the scheme-E control step in plain NumPy (readable
transcriptions of `crates/cram-core/src/plant/` and `controller/elastic.rs`, `network/`), and
the same step ported to Numba."""

from __future__ import annotations

import math
import time

import numpy as np

# Table I of the paper (the defaults of `ElasticArmConfig`).
LINK_MASSES = np.array([1.0, 1.0])
TIP_MASSES = np.array([2.0, 1.0])
LENGTHS = np.array([1.0, 1.0])
MOTOR_INERTIAS = np.array([0.4, 0.2])
STIFFNESS = np.array([10.0, 5.0])
DAMPING = np.array([0.00627658, 0.002175])
H = 1e-3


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
