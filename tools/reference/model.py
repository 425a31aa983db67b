#!/usr/bin/env python3
"""Independent reference implementation of the driveline model of docs/model.md.

Plain Python 3 (standard library only).  It follows docs/model.md's formulas literally, so that
the Rust engine can be checked against it number by number; it is written for clarity, not
for speed.

Usage
-----
    python3 tools/reference/model.py [--set name=value ...]
        simulate (settle, then measure over the window) and print the section-10 measures
        as one JSON object.
    python3 tools/reference/model.py --initial-rhs [--set ...]
        print {"state": [31 values], "derivative": [31 values]}: the initial condition of
        section 7 and the right-hand side there (t = 0).
    python3 tools/reference/model.py --modes [--set ...]
        print the linearised natural frequencies of section 8 (Hz) and the RK4 dt bound.
    python3 tools/reference/model.py --self-test
        run the static-start and energy-conservation checks and print their results.
    python3 tools/reference/model.py --list
        print the settable parameter names with their defaults.

State order (section 7), 31 values:
    0..14   θ1, θ3, θ5, θP, θG, θL, θR, xP, yP, zP, xG, yG, zG, ym, zm
    15..29  their rates, same order
    30      η, the integral state of the speed governor
"""

import json
import math
import sys
import time

# ----------------------------------------------------------------------------------------
# Parameters (docs/model.md section 9).  Settable from the command line with --set name=value.
# Units are in the names; everything is converted to SI in build_model().
# ----------------------------------------------------------------------------------------

DEFAULTS = {
    # design variables (Table 5)
    "flywheel_inertia_kgm2": 0.2,
    "support_span_mm": 82.5,
    "axis_offset_mm": 38.0,
    "backlash_mm": 0.15,  # full backlash, = 2b
    # operating point
    "speed_rpm": 1500.0,
    "torque_nm": 50.0,
    "fluct_torque_nm": 5.0,
    "fluct_order": 2.0,
    "fluct_phase_deg": 0.0,
    # Cardan joints
    "alpha1_deg": 0.5,
    "alpha2_deg": 0.1,
    "alpha3_deg": 0.5,
    "joint1_phase_deg": 0.0,
    "joint2_phase_deg": 0.0,
    "joint3_phase_deg": 0.0,
    # shafts
    "shaft_damping_ratio": None,  # None: c1..c5 = 1.3, 1.3, 0.44, 10, 10
    "stiffness_from_geometry": 0,  # 1: k1, k2 from Eq. 2 and the tube geometry
    "half_shaft_damping_nms_per_rad": 10.0,  # c4 = c5 when no ratio is given
    # mesh
    "mesh_stiffness_n_per_m": 2.0e8,
    "mesh_damping_ratio": 0.07,
    "mesh_damping_in_backlash": 1,
    "mesh_ripple_amp_1": 0.10,
    "mesh_ripple_phase_1_deg": 0.0,
    "te_amp_1_um": 5.0,
    "te_phase_1_deg": 0.0,
    # bearings of the reducer (Table 3)
    "pinion_bearing_damping_ns_per_m": 1050.0,
    "gear_bearing_damping_ns_per_m": 1000.0,
    # intermediate support
    "support_mass_kg": 2.5,
    "support_damping_ns_per_m": 30.0,
    # governor
    "governor_bandwidth_hz": 2.0,
    "governor_damping_ratio": 0.7,
    # integration
    "dt_s": 1.0e-5,
    "settle_s": 1.0,
    "window_s": 0.4,
}

BOOLEAN_NAMES = {"mesh_damping_in_backlash", "stiffness_from_geometry"}

# Fixed data (docs/model.md section 9, Tables 1-3 and the assumed values).
J1, J2, J3, J4, J5, J6 = 0.00095, 0.00211, 0.00238, 0.00198, 0.000955, 0.0171  # kg m^2
J7 = 0.032  # gear + carrier, kg m^2
J8 = J9 = 1.5  # wheel + brake rotor, kg m^2
K1_TABLE, K2_TABLE, K3_TABLE = 51945.0, 30031.0, 651.12  # N m / rad
C1_TABLE, C2_TABLE, C3_TABLE = 1.3, 1.3, 0.44  # N m s / rad
K4 = K5 = 8000.0  # half shafts, N m / rad
N1, N2 = 10, 41
DELTA1_DEG, ALPHA_N_DEG, BETA1_REF_DEG, BETA2_DEG = 12.75, 21.25, 47.97, 28.27
R1_REF_MM, R2_MM = 18.8, 71.7
E_REF_MM = 38.0
M_P, M_G = 1.037, 6.162  # kg
K_PX, K_PY, K_PZ = 8.6e8, 1.6e9, 1.6e9  # N/m
K_GX, K_GY, K_GZ = 2.8e9, 6.9e8, 2.8e9  # N/m
KB_N_PER_MM, KS_N_PER_MM = 475.0, 45.0
# tube geometry of section 6
TUBE_D_MM, TUBE_DI_MM, TUBE_G_PA = 60.0, 54.0, 80.0e9
L1_SHAFT_MM, L2_SHAFT_MM = 673.9, 1165.6

N_STATE = 31


class ModelError(Exception):
    """A configuration the model refuses (bad name, bad value, unstable dt)."""


def parse_value(name, text):
    if name not in DEFAULTS:
        raise ModelError("unknown parameter name %r (known: %s)" % (name, ", ".join(sorted(DEFAULTS))))
    t = text.strip()
    if name in BOOLEAN_NAMES:
        low = t.lower()
        if low in ("1", "true", "yes", "on"):
            return 1
        if low in ("0", "false", "no", "off"):
            return 0
        raise ModelError("parameter %s must be 0 or 1, got %r" % (name, text))
    if name == "shaft_damping_ratio" and t.lower() in ("none", "null", ""):
        return None
    try:
        v = float(t)
    except ValueError:
        raise ModelError("parameter %s must be a number, got %r" % (name, text))
    if not math.isfinite(v):
        raise ModelError("parameter %s must be finite, got %r" % (name, text))
    return v


def whole_steps(duration, dt, name):
    """Number of steps in a duration that must be a whole multiple of dt."""
    n = round(duration / dt)
    if n < 0 or abs(n * dt - duration) > 1e-9 * max(abs(duration), dt):
        raise ModelError("%s = %r is not a whole multiple of dt_s = %r" % (name, duration, dt))
    return int(n)


# ----------------------------------------------------------------------------------------
# Model construction: all derived constants in SI.
# ----------------------------------------------------------------------------------------


class Model:
    pass


def build_model(params):
    p = dict(DEFAULTS)
    p.update(params)
    m = Model()
    m.params = p
    deg = math.pi / 180.0

    # inertias
    m.J_fw = p["flywheel_inertia_kgm2"]
    m.J1, m.J2, m.J3, m.J4, m.J5, m.J6 = J1, J2, J3, J4, J5, J6
    m.J7, m.J8, m.J9 = J7, J8, J9
    for name in ("flywheel_inertia_kgm2", "support_mass_kg"):
        if not p[name] > 0.0:
            raise ModelError("%s must be > 0, got %r" % (name, p[name]))

    # shaft stiffness (Table 1, or Eq. 2 from the tube geometry)
    if p["stiffness_from_geometry"]:
        D = TUBE_D_MM * 1e-3
        d = TUBE_DI_MM * 1e-3
        m.k1 = math.pi * TUBE_G_PA * (D ** 4 - d ** 4) / (32.0 * L1_SHAFT_MM * 1e-3)
        m.k2 = math.pi * TUBE_G_PA * (D ** 4 - d ** 4) / (32.0 * L2_SHAFT_MM * 1e-3)
    else:
        m.k1, m.k2 = K1_TABLE, K2_TABLE
    m.k3 = K3_TABLE
    m.k4, m.k5 = K4, K5

    # shaft damping (Table 1 + assumed half shafts, or Eq. 3 from a ratio)
    zeta_s = p["shaft_damping_ratio"]
    if zeta_s is None:
        m.c1, m.c2, m.c3 = C1_TABLE, C2_TABLE, C3_TABLE
        m.c4 = m.c5 = p["half_shaft_damping_nms_per_rad"]
    else:

        def eq3(k, Ja, Jb):
            return 2.0 * zeta_s * math.sqrt(k / (1.0 / Ja + 1.0 / Jb))

        m.c1 = eq3(m.k1, m.J1, m.J2)
        m.c2 = eq3(m.k2, m.J3, m.J4)
        m.c3 = eq3(m.k3, m.J5, m.J6)
        m.c4 = eq3(m.k4, m.J7, m.J8)
        m.c5 = eq3(m.k5, m.J7, m.J9)

    # Cardan joints: bend angle alpha, phase phi, and the constants c, A, B of section 2
    m.alpha = [p["alpha1_deg"] * deg, p["alpha2_deg"] * deg, p["alpha3_deg"] * deg]
    m.phi = [p["joint1_phase_deg"] * deg, p["joint2_phase_deg"] * deg, p["joint3_phase_deg"] * deg]
    for j in range(3):
        if not abs(m.alpha[j]) < math.pi / 2:
            raise ModelError("alpha%d_deg must be inside (-90, 90)" % (j + 1))
    m.cos_alpha = [math.cos(a) for a in m.alpha]
    m.A = [(1.0 + c * c) / (2.0 * c) for c in m.cos_alpha]
    m.B = [(1.0 - c * c) / (2.0 * c) for c in m.cos_alpha]

    # motor, governor, brakes
    m.Omega = p["speed_rpm"] * 2.0 * math.pi / 60.0
    m.T0 = p["torque_nm"]
    m.Ta = p["fluct_torque_nm"]
    m.n_e = p["fluct_order"]
    m.phi_f = p["fluct_phase_deg"] * deg
    m.i_ratio = N2 / N1
    m.J_eq = (m.J_fw + m.J1 + m.J2 + m.J3 + m.J4 + m.J5 + m.J6
              + (m.J7 + m.J8 + m.J9) / (m.i_ratio * m.i_ratio))
    omega_c = 2.0 * math.pi * p["governor_bandwidth_hz"]
    zeta_c = p["governor_damping_ratio"]
    m.Kp = 2.0 * zeta_c * omega_c * m.J_eq
    m.Ki = omega_c * omega_c * m.J_eq
    m.T_b = m.T0 * m.i_ratio / 2.0

    # hypoid geometry: axis offset -> spiral angle -> line of action
    E = p["axis_offset_mm"]
    beta1_ref = BETA1_REF_DEG * deg
    beta2 = BETA2_DEG * deg
    R_eps_mm = E_REF_MM / math.sin(beta1_ref - beta2)
    m.R_eps_mm = R_eps_mm
    if not abs(E) < R_eps_mm:
        raise ModelError("axis_offset_mm = %r: |E| must be < R_eps = %.4f mm" % (E, R_eps_mm))
    eps = math.asin(E / R_eps_mm)
    m.beta1 = beta2 + eps
    m.R1 = (R1_REF_MM * 1e-3) * math.cos(beta1_ref) / math.cos(m.beta1)
    an = ALPHA_N_DEG * deg
    d1 = DELTA1_DEG * deg
    b1 = m.beta1
    m.nx = math.cos(an) * math.sin(b1) * math.cos(d1) + math.sin(an) * math.sin(d1)
    m.ny = math.cos(an) * math.sin(b1) * math.sin(d1) - math.sin(an) * math.cos(d1)
    m.nz = math.cos(an) * math.cos(b1)
    m.lamP = m.R1 * m.nz
    m.lamG = m.lamP * N2 / N1
    m.N1 = N1

    # mesh
    m.k_m = p["mesh_stiffness_n_per_m"]
    if not m.k_m > 0.0:
        raise ModelError("mesh_stiffness_n_per_m must be > 0")
    m.b = p["backlash_mm"] * 1e-3 / 2.0
    if m.b < 0.0:
        raise ModelError("backlash_mm must be >= 0")
    m.c_m = 2.0 * p["mesh_damping_ratio"] * math.sqrt(m.k_m / (1.0 / M_P + 1.0 / M_G))
    m.damping_in_backlash = bool(p["mesh_damping_in_backlash"])
    # harmonic lists (one harmonic each by default)
    m.ripple_amp = [p["mesh_ripple_amp_1"]]
    m.ripple_phase = [p["mesh_ripple_phase_1_deg"] * deg]
    m.te_amp = [p["te_amp_1_um"] * 1e-6]
    m.te_phase = [p["te_phase_1_deg"] * deg]

    # reducer translations
    m.mP, m.mG = M_P, M_G
    m.kPX, m.kPY, m.kPZ = K_PX, K_PY, K_PZ
    m.kGX, m.kGY, m.kGZ = K_GX, K_GY, K_GZ
    cP = p["pinion_bearing_damping_ns_per_m"]
    cG = p["gear_bearing_damping_ns_per_m"]
    m.cPX = m.cPY = m.cPZ = cP
    m.cGX = m.cGY = m.cGZ = cG

    # intermediate support
    m.mm = p["support_mass_kg"]
    kb = KB_N_PER_MM * 1e3
    ks = KS_N_PER_MM * 1e3
    m.kY = m.kZ = kb * ks / (kb + ks)
    m.cY = m.cZ = p["support_damping_ns_per_m"]
    s_mm = p["support_span_mm"]
    if not (s_mm > 0.0 and s_mm < L1_SHAFT_MM):
        raise ModelError("support_span_mm = %r must satisfy 0 < s < l1 = %r mm" % (s_mm, L1_SHAFT_MM))
    m.L1 = (L1_SHAFT_MM - s_mm) * 1e-3
    m.L2 = s_mm * 1e-3
    m.L3 = (L2_SHAFT_MM + s_mm) * 1e-3

    # integration
    m.dt = p["dt_s"]
    if not m.dt > 0.0:
        raise ModelError("dt_s must be > 0")
    m.n_settle = whole_steps(p["settle_s"], m.dt, "settle_s")
    m.n_window = whole_steps(p["window_s"], m.dt, "window_s")
    if m.n_window < 1:
        raise ModelError("window_s must hold at least one step")
    return m


# ----------------------------------------------------------------------------------------
# Cardan joint (section 2): continuous g, and g', g''.
# ----------------------------------------------------------------------------------------


def cardan_g(m, j, theta):
    """Output angle of joint j (0, 1, 2) for input angle theta (continuous form)."""
    s = math.sin(theta + m.phi[j])
    k = math.cos(theta + m.phi[j])
    c = m.cos_alpha[j]
    return theta + math.atan((1.0 - c) * s * k / (c * k * k + s * s))


def cardan_dg(m, j, theta):
    """g'(theta) = 1 / (A - B cos 2(theta + phi))."""
    return 1.0 / (m.A[j] - m.B[j] * math.cos(2.0 * (theta + m.phi[j])))


def cardan_ddg(m, j, theta):
    """g''(theta) = -2B sin 2(theta + phi) / (A - B cos 2(theta + phi))^2."""
    den = m.A[j] - m.B[j] * math.cos(2.0 * (theta + m.phi[j]))
    return -2.0 * m.B[j] * math.sin(2.0 * (theta + m.phi[j])) / (den * den)


# ----------------------------------------------------------------------------------------
# Mesh functions (section 5).
# ----------------------------------------------------------------------------------------


def mesh_stiffness(m, psi):
    """k_m(psi) = k_m (1 + sum a_i cos(i psi + phi_k,i))."""
    total = 0.0
    for idx in range(len(m.ripple_amp)):
        i = idx + 1
        total += m.ripple_amp[idx] * math.cos(i * psi + m.ripple_phase[idx])
    return m.k_m * (1.0 + total)


def transmission_error(m, psi):
    """e(psi) = sum e_i cos(i psi + phi_e,i)."""
    total = 0.0
    for idx in range(len(m.te_amp)):
        i = idx + 1
        total += m.te_amp[idx] * math.cos(i * psi + m.te_phase[idx])
    return total


def transmission_error_slope(m, psi):
    """de/dpsi = -sum i e_i sin(i psi + phi_e,i)."""
    total = 0.0
    for idx in range(len(m.te_amp)):
        i = idx + 1
        total += -i * m.te_amp[idx] * math.sin(i * psi + m.te_phase[idx])
    return total


def dead_zone(x, b):
    """f(x) of Eq. 27."""
    if x > b:
        return x - b
    if x < -b:
        return x + b
    return 0.0


def mesh_displacement(m, y):
    """x_n and x_n' of section 5 for state y."""
    thP, thG = y[3], y[4]
    xP, yP, zP, xG, yG, zG = y[7], y[8], y[9], y[10], y[11], y[12]
    dthP, dthG = y[18], y[19]
    dxP, dyP, dzP, dxG, dyG, dzG = y[22], y[23], y[24], y[25], y[26], y[27]
    psi = m.N1 * thP
    e = transmission_error(m, psi)
    de_dpsi = transmission_error_slope(m, psi)
    x_n = (m.nx * (xP - xG) + m.ny * (yP - yG) + m.nz * (zP - zG)
           + m.lamP * thP - m.lamG * thG - e)
    dx_n = (m.nx * (dxP - dxG) + m.ny * (dyP - dyG) + m.nz * (dzP - dzG)
            + m.lamP * dthP - m.lamG * dthG - de_dpsi * m.N1 * dthP)
    return x_n, dx_n, psi


# ----------------------------------------------------------------------------------------
# Right-hand side (sections 3-6).
# ----------------------------------------------------------------------------------------


def rhs(m, t, y):
    """Return (dy/dt, x_n, F_n) at time t, state y."""
    th1, th3, th5, thP, thG, thL, thR = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    xP, yP, zP, xG, yG, zG, ym, zm = y[7], y[8], y[9], y[10], y[11], y[12], y[13], y[14]
    dth1, dth3, dth5, dthP, dthG, dthL, dthR = y[15], y[16], y[17], y[18], y[19], y[20], y[21]
    dxP, dyP, dzP, dxG, dyG, dzG, dym, dzm = y[22], y[23], y[24], y[25], y[26], y[27], y[28], y[29]
    eta = y[30]

    # Cardan joints: dependent node angles and rates
    th2 = cardan_g(m, 0, th1)
    g1p = cardan_dg(m, 0, th1)
    g1pp = cardan_ddg(m, 0, th1)
    th4 = cardan_g(m, 1, th3)
    g2p = cardan_dg(m, 1, th3)
    g2pp = cardan_ddg(m, 1, th3)
    th6 = cardan_g(m, 2, th5)
    g3p = cardan_dg(m, 2, th5)
    g3pp = cardan_ddg(m, 2, th5)
    dth2 = g1p * dth1
    dth4 = g2p * dth3
    dth6 = g3p * dth5

    # shaft torques (section 3)
    tau1 = m.k1 * (th2 - th3) + m.c1 * (dth2 - dth3)
    tau2 = m.k2 * (th4 - th5) + m.c2 * (dth4 - dth5)
    tau3 = m.k3 * (th6 - thP) + m.c3 * (dth6 - dthP)
    tauL = m.k4 * (thG - thL) + m.c4 * (dthG - dthL)
    tauR = m.k5 * (thG - thR) + m.c5 * (dthG - dthR)

    # motor with PI governor (section 4)
    T_m = (m.T0 + m.Ta * math.sin(m.n_e * m.Omega * t + m.phi_f)
           + m.Kp * (m.Omega - dth1) + m.Ki * eta)
    deta = m.Omega - dth1

    # mesh (section 5)
    x_n, dx_n, psi = mesh_displacement(m, y)
    k_psi = mesh_stiffness(m, psi)
    if m.damping_in_backlash or abs(x_n) > m.b:
        F_n = k_psi * dead_zone(x_n, m.b) + m.c_m * dx_n
    else:
        F_n = k_psi * dead_zone(x_n, m.b)

    # torsion (section 4)
    ddth1 = (T_m - g1p * tau1 - m.J1 * g1p * g1pp * dth1 * dth1) / (m.J_fw + m.J1 * g1p * g1p)
    ddth3 = (tau1 - g2p * tau2 - m.J3 * g2p * g2pp * dth3 * dth3) / (m.J2 + m.J3 * g2p * g2p)
    ddth5 = (tau2 - g3p * tau3 - m.J5 * g3p * g3pp * dth5 * dth5) / (m.J4 + m.J5 * g3p * g3p)
    ddthP = (tau3 - m.lamP * F_n) / m.J6
    ddthG = (m.lamG * F_n - tauL - tauR) / m.J7
    ddthL = (tauL - m.T_b) / m.J8
    ddthR = (tauR - m.T_b) / m.J9

    # pinion and gear translations (Eq. 30, opposite forces)
    ddxP = (-F_n * m.nx - m.cPX * dxP - m.kPX * xP) / m.mP
    ddyP = (-F_n * m.ny - m.cPY * dyP - m.kPY * yP) / m.mP
    ddzP = (-F_n * m.nz - m.cPZ * dzP - m.kPZ * zP) / m.mP
    ddxG = (F_n * m.nx - m.cGX * dxG - m.kGX * xG) / m.mG
    ddyG = (F_n * m.ny - m.cGY * dyG - m.kGY * yG) / m.mG
    ddzG = (F_n * m.nz - m.cGZ * dzG - m.kGZ * zG) / m.mG

    # intermediate support (section 6)
    a1, a2, a3 = m.alpha
    u1 = th1 + m.phi[0]  # joint input angles including the phases
    u2 = th3 + m.phi[1]
    u3 = th5 + m.phi[2]
    T_1 = g1p * tau1
    T_2 = tau1
    T_3 = tau2
    M1o = T_1 * math.cos(u1) * math.sin(a1) / math.sqrt(1.0 + math.sin(u1) ** 2 * math.tan(a1) ** 2)
    M2i = T_2 * math.sin(u2) * math.tan(a2)
    M2o = T_2 * math.cos(u2) * math.sin(a2) / math.sqrt(1.0 + math.sin(u2) ** 2 * math.tan(a2) ** 2)
    M3i = T_3 * math.sin(u3) * math.tan(a3)
    F_Y = (M1o / m.L1 * math.cos(th2) - M2i / m.L2 * math.cos(th3)
           + M2o / m.L2 * math.cos(th4) - M3i / m.L3 * math.cos(th5))
    F_Z = (M1o / m.L1 * math.sin(th2) - M2i / m.L2 * math.sin(th3)
           + (M2o / m.L2 * math.sin(th4) - M3i / m.L3 * math.sin(th5)) * math.cos(a2))
    ddym = (F_Y - m.cY * dym - m.kY * ym) / m.mm
    ddzm = (F_Z - m.cZ * dzm - m.kZ * zm) / m.mm

    dydt = [
        dth1, dth3, dth5, dthP, dthG, dthL, dthR,
        dxP, dyP, dzP, dxG, dyG, dzG, dym, dzm,
        ddth1, ddth3, ddth5, ddthP, ddthG, ddthL, ddthR,
        ddxP, ddyP, ddzP, ddxG, ddyG, ddzG, ddym, ddzm,
        deta,
    ]
    return dydt, x_n, F_n


# ----------------------------------------------------------------------------------------
# Initial condition (section 7).
# ----------------------------------------------------------------------------------------


def initial_state(m):
    T0 = m.T0
    th1 = 0.0
    th3 = cardan_g(m, 0, th1) - T0 / m.k1
    th5 = cardan_g(m, 1, th3) - T0 / m.k2
    thP = cardan_g(m, 2, th5) - T0 / m.k3
    F0 = T0 / m.lamP
    xP = -F0 * m.nx / m.kPX
    yP = -F0 * m.ny / m.kPY
    zP = -F0 * m.nz / m.kPZ
    xG = F0 * m.nx / m.kGX
    yG = F0 * m.ny / m.kGY
    zG = F0 * m.nz / m.kGZ
    # theta_G so that x_n = sign(T0) b + F0 / k_m(psi) at t = 0
    psi = m.N1 * thP
    sign_T0 = 1.0 if T0 > 0.0 else (-1.0 if T0 < 0.0 else 0.0)
    x_target = sign_T0 * m.b + F0 / mesh_stiffness(m, psi)
    e = transmission_error(m, psi)
    rest = m.nx * (xP - xG) + m.ny * (yP - yG) + m.nz * (zP - zG) + m.lamP * thP - e
    thG = (rest - x_target) / m.lamG
    thL = thG - m.T_b / m.k4
    thR = thG - m.T_b / m.k5
    w_in = m.Omega
    w_out = m.Omega * N1 / N2
    y = [th1, th3, th5, thP, thG, thL, thR, xP, yP, zP, xG, yG, zG, 0.0, 0.0,
         w_in, w_in, w_in, w_in, w_out, w_out, w_out, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
         0.0]
    assert len(y) == N_STATE
    return y


# ----------------------------------------------------------------------------------------
# Classical RK4, fixed step, t_n = n dt.
# ----------------------------------------------------------------------------------------


def rk4_step(m, t, y, k1):
    """One RK4 step from (t, y); k1 = f(t, y) is passed in (it is also the window sample)."""
    h = m.dt
    h2 = 0.5 * h
    n = N_STATE
    y2 = [y[i] + h2 * k1[i] for i in range(n)]
    k2 = rhs(m, t + h2, y2)[0]
    y3 = [y[i] + h2 * k2[i] for i in range(n)]
    k3 = rhs(m, t + h2, y3)[0]
    y4 = [y[i] + h * k3[i] for i in range(n)]
    k4 = rhs(m, t + h, y4)[0]
    return [y[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(n)]


def is_finite_state(y):
    for v in y:
        if not math.isfinite(v):
            return False
    return True


MEASURE_KEYS = [
    "reducer_torsion_deg", "reducer_planar_m", "gear_planar_m",
    "support_accel_y_peak_ms2", "support_accel_z_peak_ms2", "support_accel_rms_ms2",
    "mesh_force_mean_n", "mesh_force_amp_n", "dte_rms_m",
    "contact_loss_frac", "backside_contact_frac", "pinion_speed_fluct_rpm",
]


def half_p2p(values):
    return 0.5 * (max(values) - min(values))


def simulate(m):
    """Settle, then sample the window; return the section-10 measures as a dict."""
    y = initial_state(m)
    n_total = m.n_settle + m.n_window  # samples at n = n_settle ... n_total - 1
    torsion = []  # thP - Omega t
    yP_s, zP_s, yG_s, zG_s = [], [], [], []
    acc_y, acc_z = [], []
    x_n_s, F_n_s = [], []
    speed_P = []
    try:
        for n in range(n_total):
            t = n * m.dt
            k1, x_n, F_n = rhs(m, t, y)
            if n >= m.n_settle:
                torsion.append(y[3] - m.Omega * t)
                yP_s.append(y[8])
                zP_s.append(y[9])
                yG_s.append(y[11])
                zG_s.append(y[12])
                acc_y.append(k1[28])
                acc_z.append(k1[29])
                x_n_s.append(x_n)
                F_n_s.append(F_n)
                speed_P.append(y[18])
            if n == n_total - 1:
                break  # the last sample needs no further step
            y = rk4_step(m, t, y, k1)
            if not is_finite_state(y):
                return diverged()
    except (OverflowError, ValueError, ZeroDivisionError):
        return diverged()
    samples = [torsion, yP_s, zP_s, yG_s, zG_s, acc_y, acc_z, x_n_s, F_n_s, speed_P]
    if not all(is_finite_state(s) for s in samples):
        return diverged()

    N_w = m.n_window
    assert len(x_n_s) == N_w
    out = {}
    out["reducer_torsion_deg"] = half_p2p(torsion) * 180.0 / math.pi
    out["reducer_planar_m"] = math.sqrt(half_p2p(yP_s) ** 2 + half_p2p(zP_s) ** 2)
    out["gear_planar_m"] = math.sqrt(half_p2p(yG_s) ** 2 + half_p2p(zG_s) ** 2)
    out["support_accel_y_peak_ms2"] = max(abs(a) for a in acc_y)
    out["support_accel_z_peak_ms2"] = max(abs(a) for a in acc_z)
    out["support_accel_rms_ms2"] = math.sqrt(
        sum(acc_y[k] * acc_y[k] + acc_z[k] * acc_z[k] for k in range(N_w)) / N_w)
    out["mesh_force_mean_n"] = sum(F_n_s) / N_w
    out["mesh_force_amp_n"] = half_p2p(F_n_s)
    x_mean = sum(x_n_s) / N_w
    out["dte_rms_m"] = math.sqrt(sum((x - x_mean) * (x - x_mean) for x in x_n_s) / N_w)
    out["contact_loss_frac"] = sum(1 for x in x_n_s if abs(x) <= m.b) / N_w
    out["backside_contact_frac"] = sum(1 for x in x_n_s if x < -m.b) / N_w
    out["pinion_speed_fluct_rpm"] = half_p2p(speed_P) * 60.0 / (2.0 * math.pi)
    # the fixed mode's result is a time history of fixed length, not a steady state
    # (docs/model.md §7b, §10)
    out["status"] = "transient"
    return out


def diverged():
    out = {k: None for k in MEASURE_KEYS}
    out["status"] = "diverged"
    return out


# ----------------------------------------------------------------------------------------
# Linearised modes (section 8) and the RK4 stability bound of section 7.
# ----------------------------------------------------------------------------------------


def jacobi_eigenvalues(a):
    """Eigenvalues of a symmetric matrix (list of lists) by cyclic Jacobi rotations."""
    n = len(a)
    a = [row[:] for row in a]
    for _sweep in range(100):
        off = sum(a[i][j] * a[i][j] for i in range(n) for j in range(n) if i != j)
        scale = sum(a[i][i] * a[i][i] for i in range(n))
        if off <= 1e-30 * scale:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if a[p][q] == 0.0:
                    continue
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # columns p, q
                    akp, akq = a[k][p], a[k][q]
                    a[k][p] = c * akp - s * akq
                    a[k][q] = s * akp + c * akq
                for k in range(n):  # rows p, q
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k] = c * apk - s * aqk
                    a[q][k] = s * apk + c * aqk
    return sorted(a[i][i] for i in range(n))


def linear_modes(m):
    """Natural frequencies in rad/s (ascending) of the linearisation of section 8."""
    masses = [m.J_fw + m.J1, m.J2 + m.J3, m.J4 + m.J5, m.J6, m.J7, m.J8, m.J9,
              m.mP, m.mP, m.mP, m.mG, m.mG, m.mG, m.mm, m.mm]
    n = len(masses)
    K = [[0.0] * n for _ in range(n)]

    def spring(i, j, k):
        K[i][i] += k
        K[j][j] += k
        K[i][j] -= k
        K[j][i] -= k

    spring(0, 1, m.k1)
    spring(1, 2, m.k2)
    spring(2, 3, m.k3)
    spring(4, 5, m.k4)
    spring(4, 6, m.k5)
    for idx, k in zip(range(7, 13), [m.kPX, m.kPY, m.kPZ, m.kGX, m.kGY, m.kGZ]):
        K[idx][idx] += k
    K[13][13] += m.kY
    K[14][14] += m.kZ
    w = [0.0, 0.0, 0.0, m.lamP, -m.lamG, 0.0, 0.0,
         m.nx, m.ny, m.nz, -m.nx, -m.ny, -m.nz, 0.0, 0.0]
    for i in range(n):
        for j in range(n):
            K[i][j] += m.k_m * w[i] * w[j]
    S = [[K[i][j] / math.sqrt(masses[i] * masses[j]) for j in range(n)] for i in range(n)]
    lam = jacobi_eigenvalues(S)
    return [math.sqrt(max(v, 0.0)) for v in lam]


def check_stability(m):
    omega_max = linear_modes(m)[-1]
    bound = 2.78 / omega_max
    if m.dt > bound:
        raise ModelError("dt_s = %r exceeds the RK4 stability bound 2.78/omega_max = %.6e s "
                         "(omega_max = %.6e rad/s)" % (m.dt, bound, omega_max))
    return bound


# ----------------------------------------------------------------------------------------
# Self-test: static start and energy conservation.
# ----------------------------------------------------------------------------------------


def total_energy(m, y):
    """Mechanical energy of the driveline (support excluded), valid for constant mesh
    stiffness and no transmission error."""
    th1, th3, th5, thP, thG, thL, thR = y[0:7]
    xP, yP, zP, xG, yG, zG = y[7:13]
    dth1, dth3, dth5, dthP, dthG, dthL, dthR = y[15:22]
    dxP, dyP, dzP, dxG, dyG, dzG = y[22:28]
    dth2 = cardan_dg(m, 0, th1) * dth1
    dth4 = cardan_dg(m, 1, th3) * dth3
    dth6 = cardan_dg(m, 2, th5) * dth5
    th2 = cardan_g(m, 0, th1)
    th4 = cardan_g(m, 1, th3)
    th6 = cardan_g(m, 2, th5)
    kin_rot = 0.5 * (m.J_fw * dth1 ** 2 + m.J1 * dth2 ** 2 + m.J2 * dth3 ** 2 + m.J3 * dth4 ** 2
                     + m.J4 * dth5 ** 2 + m.J5 * dth6 ** 2 + m.J6 * dthP ** 2 + m.J7 * dthG ** 2
                     + m.J8 * dthL ** 2 + m.J9 * dthR ** 2)
    pot_shaft = 0.5 * (m.k1 * (th2 - th3) ** 2 + m.k2 * (th4 - th5) ** 2 + m.k3 * (th6 - thP) ** 2
                       + m.k4 * (thG - thL) ** 2 + m.k5 * (thG - thR) ** 2)
    pot_bearing = 0.5 * (m.kPX * xP ** 2 + m.kPY * yP ** 2 + m.kPZ * zP ** 2
                         + m.kGX * xG ** 2 + m.kGY * yG ** 2 + m.kGZ * zG ** 2)
    x_n = mesh_displacement(m, y)[0]
    pot_mesh = 0.5 * m.k_m * dead_zone(x_n, m.b) ** 2
    kin_trans = 0.5 * (m.mP * (dxP ** 2 + dyP ** 2 + dzP ** 2) + m.mG * (dxG ** 2 + dyG ** 2 + dzG ** 2))
    return kin_rot + pot_shaft + pot_bearing + pot_mesh + kin_trans


def self_test():
    report = {}
    # 1. static start with straight joints, no ripple, TE or fluctuating torque
    static = {"alpha1_deg": 0.0, "alpha2_deg": 0.0, "alpha3_deg": 0.0, "mesh_ripple_amp_1": 0.0,
              "te_amp_1_um": 0.0, "fluct_torque_nm": 0.0, "settle_s": 0.02, "window_s": 0.02}
    m = build_model(static)
    y0 = initial_state(m)
    d0 = rhs(m, 0.0, y0)[0]
    report["static_max_abs_derivative_of_rates"] = max(abs(v) for v in d0[15:31])
    res = simulate(m)
    report["static_mesh_force_mean_n"] = res["mesh_force_mean_n"]
    report["static_T0_over_lamP_n"] = m.T0 / m.lamP
    report["static_mesh_force_rel_err"] = abs(res["mesh_force_mean_n"] - m.T0 / m.lamP) / (m.T0 / m.lamP)
    report["static_result"] = res
    # 2. energy conservation: all damping, governor, torques removed; 10 deg joints
    for dt in (1e-5, 5e-6):
        cons = {"alpha1_deg": 10.0, "alpha2_deg": 10.0, "alpha3_deg": 10.0,
                "shaft_damping_ratio": 0.0, "mesh_damping_ratio": 0.0,
                "pinion_bearing_damping_ns_per_m": 0.0, "gear_bearing_damping_ns_per_m": 0.0,
                "governor_bandwidth_hz": 0.0, "torque_nm": 0.0, "fluct_torque_nm": 0.0,
                "backlash_mm": 0.0, "mesh_ripple_amp_1": 0.0, "te_amp_1_um": 0.0, "dt_s": dt}
        m = build_model(cons)
        y = initial_state(m)
        E0 = total_energy(m, y)
        n_steps = int(round(0.05 / dt))
        emin = emax = E0
        for n in range(n_steps):
            t = n * m.dt
            k1 = rhs(m, t, y)[0]
            y = rk4_step(m, t, y, k1)
            E = total_energy(m, y)
            emin = min(emin, E)
            emax = max(emax, E)
        report["energy_dt_%g" % dt] = {
            "E0_J": E0, "E_end_J": E, "rel_drift_end": (E - E0) / E0,
            "rel_spread_max": (emax - emin) / E0,
            "pinion_speed_dev_rad_s": y[18] - m.Omega}
    return report


# ----------------------------------------------------------------------------------------
# Command line.
# ----------------------------------------------------------------------------------------


def main(argv):
    params = {}
    mode = "run"
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg == "--set":
            if i + 1 >= len(argv):
                raise ModelError("--set needs name=value")
            item = argv[i + 1]
            i += 2
        elif arg.startswith("--set="):
            item = arg[len("--set="):]
            i += 1
        elif arg in ("--initial-rhs", "--modes", "--self-test", "--list"):
            mode = arg[2:]
            i += 1
            continue
        else:
            raise ModelError("unknown argument %r" % arg)
        if "=" not in item:
            raise ModelError("--set needs name=value, got %r" % item)
        name, value = item.split("=", 1)
        name = name.strip()
        params[name] = parse_value(name, value)

    if mode == "list":
        print(json.dumps(DEFAULTS, indent=1))
        return 0
    if mode == "self-test":
        print(json.dumps(self_test(), indent=1))
        return 0
    m = build_model(params)
    if mode == "initial-rhs":
        y0 = initial_state(m)
        d0 = rhs(m, 0.0, y0)[0]
        print(json.dumps({"state": y0, "derivative": d0}))
        return 0
    if mode == "modes":
        omegas = linear_modes(m)
        print(json.dumps({"natural_frequencies_hz": [w / (2.0 * math.pi) for w in omegas],
                          "omega_max_rad_s": omegas[-1], "dt_bound_s": 2.78 / omegas[-1]}))
        return 0
    check_stability(m)
    print(json.dumps(simulate(m)))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except ModelError as err:
        print("error: %s" % err, file=sys.stderr)
        sys.exit(2)
