#!/usr/bin/env python3
"""A numba peer of `sweep bench`: the same work, written in Python and compiled by numba.

Usage:
    numba_peer.py [SWEEP] [--sets N] [--steps S] [--threads T] [--repeat R]
                  [--check-steps K] [--no-bench] [--json]

    SWEEP            the sweep binary (default target/release/sweep)
    --sets N         parameter sets timed (default 4096, as `sweep bench`)
    --steps S        RK4 steps per set (default 2000, as `sweep bench`)
    --threads T      worker threads (default: every core)
    --repeat R       timed runs of each, the best counts (default 3)
    --check-steps K  steps of the self-check's window (default 2000)
    --no-bench       leave out `sweep bench`, print the peer's figure alone
    --json           print one JSON object

The work is that of `sweep bench` (crates/sweep/src/bench.rs, bench_simulation): the default
parameter set in the fixed mode, settle_s = 0, a window of S steps at dt = 1e-5 s, every step
measured, N sets. One set is one iteration of a `prange` (`@njit(parallel=True,
fastmath=False)`: IEEE arithmetic, no reassociation, as the engine), and per step it does
what the engine's batch path does per set-step:

- one classical RK4 step of the 31-value state, its four right-hand sides written with the
  engine's economy of transcendental functions (one sin/cos pair and one atan per Cardan
  joint, the joint's derivatives and output angle from them algebraically, one sin for the
  motor ripple, one sin/cos pair of the mesh phase; docs/model.md §2-6); the last sample of
  the window takes one right-hand side only, as in the engine;
- the section-10 measure accumulation of the sample: seven running min/max pairs (θP − Ω·t,
  yP, zP, yG, zG, F_n, θP'), two running peaks |ym''|, |zm''|, the sums of ym''² + zm''², of
  F_n, of x_n and x_n² about the first sample, the two contact counts;
- the section-10c order accumulation: one DFT bin of each of the 7 signals at each of the 6
  default orders (1, 2, 4, fluct, mesh, 2mesh) by a rotating phasor;
- the divergence test of section 10b: every state value and derivative finite, θ1, θ3, θ5 and
  N1·θP within ±1e6 rad (a set that fails stops, as in the engine).

The constants of each set (a numpy record per set) and its initial state come from
tools/reference/model.py, the independent pure-Python implementation CI cross-checks the
engine against (tests/reference_check.py), built once and copied to every set; only the
integration is numba's. What the peer does not do: it has exactly one mesh-ripple and one
transmission-error harmonic (the default model's; the engine loops over up to its
maximum), no periodic steady state and no run-up (`sweep bench` times neither), and no
status rule beyond `diverged` (the plausibility limits of §10b are a handful of comparisons
per set, not per step).

It checks itself first: one set over a window of K steps against `sweep simulate --json --set
periodic_steady_state=0 --set settle_s=0 --set window_s=K·dt`, every one of the 12 measures
and the 42 order amplitudes to 1e-6 relative (an amplitude below 1e-9 of the largest of its
signal, a rounding residue, absolutely); exit 1 on a disagreement. Then it compiles (a warm-up
run, untimed) and times N sets × S steps on T threads, best of R, alternating with
`sweep bench --json --sets N --steps S --threads T` (unless --no-bench), and prints both
throughputs [set-steps/s] and the ratio batch/numba.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DT_S = 1.0e-5
TOLERANCE = 1e-6
MEASURES = [
    "reducer_torsion_deg", "reducer_planar_m", "gear_planar_m",
    "support_accel_y_peak_ms2", "support_accel_z_peak_ms2", "support_accel_rms_ms2",
    "mesh_force_mean_n", "mesh_force_amp_n", "dte_rms_m",
    "contact_loss_frac", "backside_contact_frac", "pinion_speed_fluct_rpm",
]
SIGNALS = [("support_accel_y", "ms2"), ("support_accel_z", "ms2"), ("pinion_torsion", "deg"),
           ("mesh_force", "n"), ("dte", "m"), ("pinion_y", "m"), ("pinion_z", "m")]
ORDER_TOKENS = ["1", "2", "4", "fluct", "mesh", "2mesh"]
N_STATE = 31
MAX_ANGLE_RAD = 1.0e6

# A set's constants, one numpy record: the quantities of docs/model.md §2-6 in SI units,
# inverses where the equations divide by them (as the engine keeps them).
FIELDS = """
j_fw j1 j2 j3 j4 j5 inv_j6 inv_j7 inv_j8 inv_j9 k1 k2 k3 k4 k5 c1 c2 c3 c4 c5
cos_a1 cos_a2 cos_a3 phi1 phi2 phi3 cos_phi1 sin_phi1 cos_phi2 sin_phi2 cos_phi3 sin_phi3
sin_a1 sin_a2 tan_a2 tan_a3 omega t0 ta fluct_omega phi_f kp ki brake_torque
nx ny nz lam_p lam_g n1 km b cm damping_in_backlash
ripple_amp ripple_cos ripple_sin te_amp te_cos te_sin
inv_mp inv_mg kpx kpy kpz kgx kgy kgz cpx cpy cpz cgx cgy cgz
inv_mm ky kz cy cz inv_l1 inv_l2 inv_l3
""".split()


def fail(message: str, code: int = 2):
    print(f"numba_peer.py: {message}", file=sys.stderr)
    sys.exit(code)


try:
    import numpy as np
    from numba import njit, prange
    import numba
except ImportError as e:  # a clear message, not a traceback
    fail(f"needs numpy and numba ({e}); install them with `python3 -m pip install numba numpy`")


def reference_module():
    """tools/reference/model.py, imported as it is."""
    path = ROOT / "tools" / "reference" / "model.py"
    spec = importlib.util.spec_from_file_location("reference_model", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def default_set(steps: int):
    """(constants record, initial state, orders' (cos, sin) of k·Ω·dt) of the default model
    with a window of `steps` steps."""
    ref = reference_module()
    m = ref.build_model({"settle_s": 0.0, "window_s": steps * DT_S, "dt_s": DT_S})
    if len(m.ripple_amp) != 1 or len(m.te_amp) != 1:
        fail("the reference model has more than one mesh harmonic; the peer has one")
    a1, a2, a3 = m.alpha
    v = {
        "j_fw": m.J_fw, "j1": m.J1, "j2": m.J2, "j3": m.J3, "j4": m.J4, "j5": m.J5,
        "inv_j6": 1.0 / m.J6, "inv_j7": 1.0 / m.J7, "inv_j8": 1.0 / m.J8, "inv_j9": 1.0 / m.J9,
        "k1": m.k1, "k2": m.k2, "k3": m.k3, "k4": m.k4, "k5": m.k5,
        "c1": m.c1, "c2": m.c2, "c3": m.c3, "c4": m.c4, "c5": m.c5,
        "cos_a1": m.cos_alpha[0], "cos_a2": m.cos_alpha[1], "cos_a3": m.cos_alpha[2],
        "phi1": m.phi[0], "phi2": m.phi[1], "phi3": m.phi[2],
        "cos_phi1": math.cos(m.phi[0]), "sin_phi1": math.sin(m.phi[0]),
        "cos_phi2": math.cos(m.phi[1]), "sin_phi2": math.sin(m.phi[1]),
        "cos_phi3": math.cos(m.phi[2]), "sin_phi3": math.sin(m.phi[2]),
        "sin_a1": math.sin(a1), "sin_a2": math.sin(a2), "tan_a2": math.tan(a2),
        "tan_a3": math.tan(a3),
        "omega": m.Omega, "t0": m.T0, "ta": m.Ta, "fluct_omega": m.n_e * m.Omega,
        "phi_f": m.phi_f, "kp": m.Kp, "ki": m.Ki, "brake_torque": m.T_b,
        "nx": m.nx, "ny": m.ny, "nz": m.nz, "lam_p": m.lamP, "lam_g": m.lamG, "n1": m.N1,
        "km": m.k_m, "b": m.b, "cm": m.c_m,
        "damping_in_backlash": 1.0 if m.damping_in_backlash else 0.0,
        "ripple_amp": m.ripple_amp[0], "ripple_cos": math.cos(m.ripple_phase[0]),
        "ripple_sin": math.sin(m.ripple_phase[0]),
        "te_amp": m.te_amp[0], "te_cos": math.cos(m.te_phase[0]),
        "te_sin": math.sin(m.te_phase[0]),
        "inv_mp": 1.0 / m.mP, "inv_mg": 1.0 / m.mG,
        "kpx": m.kPX, "kpy": m.kPY, "kpz": m.kPZ, "kgx": m.kGX, "kgy": m.kGY, "kgz": m.kGZ,
        "cpx": m.cPX, "cpy": m.cPY, "cpz": m.cPZ, "cgx": m.cGX, "cgy": m.cGY, "cgz": m.cGZ,
        "inv_mm": 1.0 / m.mm, "ky": m.kY, "kz": m.kZ, "cy": m.cY, "cz": m.cZ,
        "inv_l1": 1.0 / m.L1, "inv_l2": 1.0 / m.L2, "inv_l3": 1.0 / m.L3,
    }
    assert sorted(v) == sorted(FIELDS), set(v) ^ set(FIELDS)
    record = np.zeros((), dtype=[(f, np.float64) for f in FIELDS])
    for f in FIELDS:
        record[f] = v[f]
    y0 = np.array(ref.initial_state(m), dtype=np.float64)
    orders = [1.0, 2.0, 4.0, m.n_e, float(m.N1), 2.0 * m.N1]
    rot = np.array([[math.cos(k * m.Omega * DT_S), math.sin(k * m.Omega * DT_S)] for k in orders])
    return record, y0, rot


# ------------------------------------------------------------------------------------------
# The right-hand side (docs/model.md §2-6)
# ------------------------------------------------------------------------------------------


@njit(fastmath=False, cache=False)
def joint(theta, c, phi):
    """Cardan joint of bend cosine c, phase phi at input angle theta (§2): g, g', g'', the
    input yoke's sin and cos, and 1/sqrt(Q), Q = c²k² + s² = c·(A − B·cos 2(θ+φ)), so that
    g' = c/Q, g'' = −2c(1 − c²)·s·k/Q², cos(g + φ) = c·k/sqrt(Q), sin(g + φ) = s/sqrt(Q)."""
    s = math.sin(theta + phi)
    k = math.cos(theta + phi)
    sk = s * k
    ss = s * s
    kk = k * k
    g = theta + math.atan((1.0 - c) * sk / (c * kk + ss))
    q = c * c * kk + ss
    inv_q = 1.0 / q
    g1 = c * inv_q
    g2 = -2.0 * c * (1.0 - c * c) * sk * inv_q * inv_q
    return g, g1, g2, s, k, q


@njit(fastmath=False, cache=False)
def rhs(d, t, y, dy):
    """dy/dt = f(t, y) of §4-6 into dy; returns (x_n, F_n)."""
    g1, g1p, g1pp, s1, k1_, q1 = joint(y[0], d.cos_a1, d.phi1)
    g2, g2p, g2pp, s2, k2_, q2 = joint(y[1], d.cos_a2, d.phi2)
    g3, g3p, g3pp, s3, k3_, _ = joint(y[2], d.cos_a3, d.phi3)
    w1, w3, w5, wp, wg, wl, wr = y[15], y[16], y[17], y[18], y[19], y[20], y[21]

    # shaft torques (§3)
    tau1 = d.k1 * (g1 - y[1]) + d.c1 * (g1p * w1 - w3)
    tau2 = d.k2 * (g2 - y[2]) + d.c2 * (g2p * w3 - w5)
    tau3 = d.k3 * (g3 - y[3]) + d.c3 * (g3p * w5 - wp)
    tau_l = d.k4 * (y[4] - y[5]) + d.c4 * (wg - wl)
    tau_r = d.k5 * (y[4] - y[6]) + d.c5 * (wg - wr)

    # motor with its PI governor (§4)
    torque_m = (d.t0 + d.ta * math.sin(d.fluct_omega * t + d.phi_f)
                + d.kp * (d.omega - w1) + d.ki * y[30])

    # hypoid mesh (§5): one ripple and one transmission-error harmonic
    psi = d.n1 * y[3]
    sp = math.sin(psi)
    cp = math.cos(psi)
    km = d.km * (1.0 + d.ripple_amp * (cp * d.ripple_cos - sp * d.ripple_sin))
    te = d.te_amp * (cp * d.te_cos - sp * d.te_sin)
    dte = -d.te_amp * (sp * d.te_cos + cp * d.te_sin)
    xn = (d.nx * (y[7] - y[10]) + d.ny * (y[8] - y[11]) + d.nz * (y[9] - y[12])
          + d.lam_p * y[3] - d.lam_g * y[4] - te)
    xn_rate = (d.nx * (y[22] - y[25]) + d.ny * (y[23] - y[26]) + d.nz * (y[24] - y[27])
               + d.lam_p * wp - d.lam_g * wg - dte * d.n1 * wp)
    b = d.b
    if xn > b:
        f = xn - b
        contact = 1.0
    elif xn < -b:
        f = xn + b
        contact = 1.0
    else:
        f = 0.0
        contact = d.damping_in_backlash
    fn = km * f + d.cm * contact * xn_rate

    # torsion (§4)
    dy[15] = (torque_m - g1p * tau1 - d.j1 * g1p * g1pp * w1 * w1) / (d.j_fw + d.j1 * g1p * g1p)
    dy[16] = (tau1 - g2p * tau2 - d.j3 * g2p * g2pp * w3 * w3) / (d.j2 + d.j3 * g2p * g2p)
    dy[17] = (tau2 - g3p * tau3 - d.j5 * g3p * g3pp * w5 * w5) / (d.j4 + d.j5 * g3p * g3p)
    dy[18] = (tau3 - d.lam_p * fn) * d.inv_j6
    dy[19] = (d.lam_g * fn - tau_l - tau_r) * d.inv_j7
    dy[20] = (tau_l - d.brake_torque) * d.inv_j8
    dy[21] = (tau_r - d.brake_torque) * d.inv_j9

    # pinion and gear translations (Eq. 30)
    dy[22] = (-fn * d.nx - d.cpx * y[22] - d.kpx * y[7]) * d.inv_mp
    dy[23] = (-fn * d.ny - d.cpy * y[23] - d.kpy * y[8]) * d.inv_mp
    dy[24] = (-fn * d.nz - d.cpz * y[24] - d.kpz * y[9]) * d.inv_mp
    dy[25] = (fn * d.nx - d.cgx * y[25] - d.kgx * y[10]) * d.inv_mg
    dy[26] = (fn * d.ny - d.cgy * y[26] - d.kgy * y[11]) * d.inv_mg
    dy[27] = (fn * d.nz - d.cgz * y[27] - d.kgz * y[12]) * d.inv_mg

    # intermediate support (§6): M1o = T_1·sin α1·cos(g1 + φ1), since c²(1 + s²·tan²α) = Q
    r1 = 1.0 / math.sqrt(q1)
    r2 = 1.0 / math.sqrt(q2)
    cos_out1, sin_out1 = d.cos_a1 * k1_ * r1, s1 * r1
    cos_out2, sin_out2 = d.cos_a2 * k2_ * r2, s2 * r2
    m1o = g1p * tau1 * d.sin_a1 * cos_out1
    m2i = tau1 * s2 * d.tan_a2
    m2o = tau1 * d.sin_a2 * cos_out2
    m3i = tau2 * s3 * d.tan_a3
    # node angles without the phases: θ2 = (g1 + φ1) − φ1, θ3, θ4, θ5 likewise
    cos2 = cos_out1 * d.cos_phi1 + sin_out1 * d.sin_phi1
    sin2 = sin_out1 * d.cos_phi1 - cos_out1 * d.sin_phi1
    cos3 = k2_ * d.cos_phi2 + s2 * d.sin_phi2
    sin3 = s2 * d.cos_phi2 - k2_ * d.sin_phi2
    cos4 = cos_out2 * d.cos_phi2 + sin_out2 * d.sin_phi2
    sin4 = sin_out2 * d.cos_phi2 - cos_out2 * d.sin_phi2
    cos5 = k3_ * d.cos_phi3 + s3 * d.sin_phi3
    sin5 = s3 * d.cos_phi3 - k3_ * d.sin_phi3
    f1, f2i, f2o, f3 = m1o * d.inv_l1, m2i * d.inv_l2, m2o * d.inv_l2, m3i * d.inv_l3
    fy = f1 * cos2 - f2i * cos3 + f2o * cos4 - f3 * cos5
    fz = f1 * sin2 - f2i * sin3 + (f2o * sin4 - f3 * sin5) * d.cos_a2
    dy[28] = (fy - d.cy * y[28] - d.ky * y[13]) * d.inv_mm
    dy[29] = (fz - d.cz * y[29] - d.kz * y[14]) * d.inv_mm

    for i in range(15):
        dy[i] = y[i + 15]
    dy[30] = d.omega - w1
    return xn, fn


# ------------------------------------------------------------------------------------------
# The time loop of one set: RK4, measures, orders, divergence test
# ------------------------------------------------------------------------------------------


@njit(fastmath=False, cache=False)
def sound(d, y, k):
    """The divergence test of §10b on the state after a step and its first-stage derivative."""
    if not abs(d.n1 * y[3]) < MAX_ANGLE_RAD:
        return False
    for i in (0, 1, 2):
        if not abs(y[i]) < MAX_ANGLE_RAD:
            return False
    for i in range(N_STATE):
        if not (math.isfinite(y[i]) and math.isfinite(k[i])):
            return False
    return True


@njit(fastmath=False, cache=False)
def run_set(d, y0, rot, steps, dt, measures, amplitudes):
    """One set: `steps` samples, steps − 1 RK4 steps; the 12 measures into `measures` (NaN
    when it diverged) and the 6 × 7 order amplitudes into `amplitudes`."""
    n_orders = rot.shape[0]
    y = y0.copy()
    k = np.empty(N_STATE)
    k1 = np.empty(N_STATE)
    tmp = np.empty(N_STATE)
    acc = np.empty(N_STATE)
    lo = np.full(7, np.inf)
    hi = np.full(7, -np.inf)
    sig = np.empty(7)
    re = np.zeros((7, n_orders))
    im = np.zeros((7, n_orders))
    pc = np.ones(n_orders)
    ps = np.zeros(n_orders)
    peak_y = peak_z = accel_sq = force_sum = 0.0
    disp_ref = disp_sum = disp_sq = 0.0
    gap = backside = 0.0
    half = 0.5 * dt
    sixth = dt / 6.0
    for n in range(steps):
        t = n * dt
        xn, fn = rhs(d, t, y, k1)
        # the sample at (t, y): measures (§10)
        theta = y[3] - d.omega * t
        sig[0], sig[1], sig[2], sig[3] = theta, y[8], y[9], y[11]
        sig[4], sig[5], sig[6] = y[12], fn, y[18]
        for i in range(7):
            lo[i] = min(lo[i], sig[i])
            hi[i] = max(hi[i], sig[i])
        ay, az = k1[28], k1[29]
        peak_y = max(peak_y, abs(ay))
        peak_z = max(peak_z, abs(az))
        accel_sq += ay * ay + az * az
        force_sum += fn
        if n == 0:
            disp_ref = xn
        dx = xn - disp_ref
        disp_sum += dx
        disp_sq += dx * dx
        if abs(xn) <= d.b:
            gap += 1.0
        if xn < -d.b:
            backside += 1.0
        # orders (§10c): the signals, one DFT bin each by a rotating phasor
        sig[0], sig[1], sig[2], sig[3] = ay, az, theta, fn
        sig[4], sig[5], sig[6] = xn, y[8], y[9]
        for j in range(n_orders):
            c, s = pc[j], ps[j]
            for i in range(7):
                re[i, j] += sig[i] * c
                im[i, j] += sig[i] * s
            pc[j] = c * rot[j, 0] - s * rot[j, 1]
            ps[j] = s * rot[j, 0] + c * rot[j, 1]
        if n == steps - 1:
            break  # the last sample needs no further step
        # the rest of the RK4 step from (t, y), k1 = f(t, y)
        for i in range(N_STATE):
            acc[i] = k1[i]
            tmp[i] = y[i] + half * k1[i]
        rhs(d, t + half, tmp, k)
        for i in range(N_STATE):
            acc[i] += 2.0 * k[i]
            tmp[i] = y[i] + half * k[i]
        rhs(d, t + half, tmp, k)
        for i in range(N_STATE):
            acc[i] += 2.0 * k[i]
            tmp[i] = y[i] + dt * k[i]
        rhs(d, t + dt, tmp, k)
        for i in range(N_STATE):
            y[i] += sixth * (acc[i] + k[i])
        if not sound(d, y, k1):
            measures[:] = np.nan
            amplitudes[:, :] = np.nan
            return
    count = float(steps)
    rad_to_deg = 180.0 / math.pi
    mean_dx = disp_sum / count
    measures[0] = 0.5 * (hi[0] - lo[0]) * rad_to_deg
    measures[1] = math.hypot(0.5 * (hi[1] - lo[1]), 0.5 * (hi[2] - lo[2]))
    measures[2] = math.hypot(0.5 * (hi[3] - lo[3]), 0.5 * (hi[4] - lo[4]))
    measures[3] = peak_y
    measures[4] = peak_z
    measures[5] = math.sqrt(accel_sq / count)
    measures[6] = force_sum / count
    measures[7] = 0.5 * (hi[5] - lo[5])
    measures[8] = math.sqrt(max(disp_sq / count - mean_dx * mean_dx, 0.0))
    measures[9] = gap / count
    measures[10] = backside / count
    measures[11] = 0.5 * (hi[6] - lo[6]) * 60.0 / (2.0 * math.pi)
    for i in range(7):
        scale = rad_to_deg if i == 2 else 1.0
        for j in range(n_orders):
            amplitudes[i, j] = 2.0 * math.hypot(re[i, j], im[i, j]) / count * scale


@njit(parallel=True, fastmath=False, cache=False)
def run_sets(sets, y0s, rot, steps, dt, measures, amplitudes):
    """Every set of `sets` (records) from its row of `y0s`, in parallel over the sets."""
    for s in prange(sets.shape[0]):
        run_set(sets[s], y0s[s], rot, steps, dt, measures[s], amplitudes[s])


def simulate(n_sets: int, steps: int):
    """(seconds, measures, amplitudes) of n_sets default sets of `steps` steps; the sets are
    built (copies of the default's constants and initial state) inside the timed span."""
    record, y0, rot = default_set(steps)
    start = time.perf_counter()
    sets = np.repeat(record.reshape(1), n_sets)
    y0s = np.repeat(y0.reshape(1, -1), n_sets, axis=0)
    measures = np.empty((n_sets, len(MEASURES)))
    amplitudes = np.empty((n_sets, len(SIGNALS), len(ORDER_TOKENS)))
    run_sets(sets, y0s, rot, steps, DT_S, measures, amplitudes)
    return time.perf_counter() - start, measures, amplitudes


# ------------------------------------------------------------------------------------------
# Self-check, timing, comparison
# ------------------------------------------------------------------------------------------


def run_sweep(sweep: str, args: list[str]) -> dict:
    try:
        r = subprocess.run([sweep, *args], capture_output=True, text=True, timeout=3600)
    except OSError as e:
        fail(f"cannot run {sweep}: {e}")
    if r.returncode != 0:
        fail(f"`{sweep} {' '.join(args)}` failed (exit {r.returncode}):\n{r.stderr.strip()}")
    try:
        return json.loads(r.stdout)
    except json.JSONDecodeError as e:
        fail(f"`{sweep} {' '.join(args)}` printed no JSON object: {e}")


def relative_difference(a: float, b: float, floor: float) -> float:
    scale = max(abs(a), abs(b))
    if scale <= floor:
        return 0.0 if scale == 0.0 else abs(a - b) / max(floor, 1e-300)
    return abs(a - b) / scale


def self_check(sweep: str, steps: int) -> float:
    """The peer's one set against `sweep simulate` over a window of `steps` steps; exits 1 on
    a disagreement. Returns the worst relative difference."""
    window = repr(steps * DT_S)
    rust = run_sweep(sweep, ["simulate", "--json", "--set", "periodic_steady_state=0",
                             "--set", "settle_s=0", "--set", f"window_s={window}"])
    if rust.get("status") != "transient":
        fail(f"sweep simulate's status is {rust.get('status')!r}, not 'transient'", 1)
    _, measures, amplitudes = simulate(1, steps)
    bad, worst = [], 0.0
    for i, name in enumerate(MEASURES):
        mine, theirs = float(measures[0, i]), rust[name]
        err = relative_difference(mine, theirs, 1e-300)
        worst = max(worst, err)
        if not err <= TOLERANCE:
            bad.append(f"{name}: numba {mine!r}, sweep {theirs!r} (relative {err:.2e})")
    orders = rust.get("orders") or {}
    for i, (signal, unit) in enumerate(SIGNALS):
        columns = [f"{signal}_o{tok}_{unit}" for tok in ORDER_TOKENS]
        missing = [c for c in columns if c not in orders]
        if missing:
            fail(f"sweep simulate --json has no order column {missing[0]}", 1)
        floor = 1e-9 * max(abs(orders[c]) for c in columns)
        for j, column in enumerate(columns):
            mine, theirs = float(amplitudes[0, i, j]), orders[column]
            err = relative_difference(mine, theirs, floor)
            worst = max(worst, err)
            if not err <= TOLERANCE:
                bad.append(f"{column}: numba {mine!r}, sweep {theirs!r} (relative {err:.2e})")
    if bad:
        print(f"numba peer disagrees with sweep simulate over {steps} steps "
              f"(tolerance {TOLERANCE:g} relative):\n  " + "\n  ".join(bad), file=sys.stderr)
        sys.exit(1)
    return worst


def positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number")
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} must be at least 1")
    return v


def main() -> int:
    ap = argparse.ArgumentParser(prog="numba_peer.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", nargs="?", default=str(ROOT / "target" / "release" / "sweep"),
                    help="the sweep binary (default target/release/sweep)")
    ap.add_argument("--sets", type=positive, default=4096)
    ap.add_argument("--steps", type=positive, default=2000)
    ap.add_argument("--threads", type=positive, default=None)
    ap.add_argument("--repeat", type=positive, default=3)
    ap.add_argument("--check-steps", type=positive, default=2000)
    ap.add_argument("--no-bench", action="store_true", help="leave out sweep bench")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    if a.sets > 1 << 20:
        ap.error(f"--sets {a.sets}: at most {1 << 20} (as sweep bench)")
    if a.steps > 100_000_000 or a.check_steps > 100_000_000:
        ap.error("--steps and --check-steps: at most 100000000 (as sweep bench)")
    if not (os.path.isfile(a.sweep) and os.access(a.sweep, os.X_OK)):
        ap.error(f"{a.sweep} is not an executable file (build it with "
                 "`cargo build --release -p drivesweep`, or pass its path)")
    cores = numba.config.NUMBA_NUM_THREADS
    threads = a.threads or cores
    if threads > cores:
        ap.error(f"--threads {threads}: numba has {cores} (NUMBA_NUM_THREADS)")
    numba.set_num_threads(threads)

    t0 = time.perf_counter()
    worst = self_check(a.sweep, a.check_steps)  # compiles the kernels, too
    compile_and_check_s = time.perf_counter() - t0
    simulate(threads, 2)  # warm-up of the parallel kernel on every worker, untimed
    peer, engine, bench = [], [], None
    for _ in range(a.repeat):
        s, measures, _ = simulate(a.sets, a.steps)
        if not np.isfinite(measures).all():
            fail("a timed set diverged", 1)
        peer.append(a.sets * a.steps / s)
        if not a.no_bench:
            bench = run_sweep(a.sweep, ["bench", "--json", "--sets", str(a.sets),
                                        "--steps", str(a.steps), "--threads", str(threads)])
            engine.append(bench["batch_set_steps_per_s"])
    best = max(peer)
    r = {
        "sets": a.sets,
        "steps": a.steps,
        "threads": threads,
        "numba": numba.__version__,
        "numba_threading_layer": numba.threading_layer(),
        "self_check_steps": a.check_steps,
        "self_check_worst_relative_difference": worst,
        "compile_and_check_s": compile_and_check_s,
        "numba_set_steps_per_s": best,
        "all_numba": peer,
    }
    if engine:
        r.update({
            "sweep_bench_set_steps_per_s": max(engine),
            "all_sweep_bench": engine,
            "simd": bench["simd"],
            "ratio_batch_over_numba": max(engine) / best,
        })
    if a.json:
        print(json.dumps(r))
        return 0
    print(f"self-check: 1 set, {a.check_steps} steps, 12 measures and 42 order amplitudes "
          f"within {TOLERANCE:g} of sweep simulate (worst {worst:.1e}); "
          f"compile and check {compile_and_check_s:.1f} s")
    print(f"{a.sets} sets x {a.steps} steps, {threads} threads, best of {a.repeat}:")
    print(f"  numba {numba.__version__} peer   {best:14.0f} set-steps/s")
    if engine:
        print(f"  sweep bench ({bench['simd']}) {max(engine):14.0f} set-steps/s")
        print(f"  ratio batch/numba  {max(engine) / best:14.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
