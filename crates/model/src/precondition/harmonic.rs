//! The start of the steady-state search (docs/model.md §7b): the periodic orbit by harmonic
//! balance, with the averaged Jacobian Ā of the preconditioner as its operator, before any
//! period is integrated.
//!
//! The deviation z(t) of the motion from the rigid rotation y_r(t) (the §7 initial condition
//! turning at Ω) is written as its harmonics of the period, z(t) = Σ_k Z_k·e^{ikωt} (ω =
//! 2π/T_p, |k| < S/2, S samples a period). Each iteration samples the residual of the
//! equations of motion along the trial motion,
//!
//!   R(t_j) = f(t_j, y_r(t_j) + z(t_j)) − y_r' − z'(t_j),      t_j = j·T_p/S,
//!
//! takes its harmonics R_k by FFT and corrects Z_k by (ikω·I − Ā)⁻¹·R_k: a Newton-type step
//! in the frequency domain whose operator leaves out the periodic coefficients (Cardan joints,
//! mesh ripple) and the nonlinearities, which the samples of R keep. The first iteration is the
//! linear periodic response of the averaged system to the excitation's harmonics (Cardan order
//! 2, the mesh order N1 and its harmonics, the motor ripple); each further one removes about
//! 90 % of what is left, down to the difference between the continuous orbit and the RK4
//! map's (about 1e-3 in the weighted norm at dt = 1e-5 s). The start is y_r(0) + z(0).
//!
//! The mean (k = 0) is solved with the η row of −Ā replaced by the conservation of η + θ1
//! (as in the preconditioner), so the start keeps η + θ1 of the initial condition. The other
//! harmonics go through the Hessenberg form Ā = Q·H·Qᵀ, one O(n²) solve per harmonic
//! (factored once, solved for all harmonics side by side). Where the iteration does not
//! converge, or the trial motion takes the teeth off the flank they touch at the initial
//! condition (rattle, back-flank contact: the averaged model linearised there does not hold),
//! there is no start, and the search begins at the initial condition as before; so too where
//! the orbit found brings the teeth within `MIN_MARGIN` of separating (a rattling point
//! whose attractor is an invariant circle otherwise ended `ok` on the unstable period-1 orbit
//! inside it, which the start had put the quasi-Newton steps next to).

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;

use crate::driveline::{idx, rhs, Derived, State, N_STATE};
use crate::motion::weighted_norm;
use crate::period::Period;

/// Samples per shaft revolution (S = this × q, rounded up to a power of two): harmonics up to
/// order 63 of the shaft, which the mesh order's sidebands reach (with 40 the start is 100×
/// further from the orbit).
const SAMPLES_PER_REVOLUTION: usize = 128;

/// Most iterations (about eight reach the floor of the continuous orbit).
const MAX_ITERATIONS: usize = 10;

/// A correction of the start below this weighted norm ends the iteration \[-\].
const CONVERGED: f64 = 2e-3;

/// A correction larger than this share of the one before means the iteration does not
/// converge (the averaged model does not describe the motion) \[-\].
const MAX_RATIO: f64 = 0.5;

/// A start whose orbit brings the teeth closer to the backlash's edge than this share of their
/// mean distance from it is not used \[-\]: at shaft damping 0.005, 3293 rpm (the rattle
/// point of `tests/steady.rs`, an invariant circle) the orbit came within 0.063 of it, and
/// the steps from its start ended `ok` on that orbit, unstable, inside the circle; ordinary
/// points stay above 0.5, the light-load rattle of the same tests (5 N·m, 30 N·m ripple) at
/// 0.28.
const MIN_MARGIN: f64 = 0.2;

/// A complex number as (re, im).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct C(f64, f64);

impl C {
    #[inline]
    fn div(self, o: C) -> C {
        // Smith's division
        if o.0.abs() >= o.1.abs() {
            let r = o.1 / o.0;
            let den = o.0 + o.1 * r;
            C((self.0 + self.1 * r) / den, (self.1 - self.0 * r) / den)
        } else {
            let r = o.0 / o.1;
            let den = o.0 * r + o.1;
            C((self.0 * r + self.1) / den, (self.1 * r - self.0) / den)
        }
    }
}

/// Ā = Q·H·Qᵀ with H upper Hessenberg (Householder reflections).
struct Hessenberg {
    /// Q, row-major.
    q: [[f64; N_STATE]; N_STATE],
    /// H, row-major (zero below the first subdiagonal).
    h: [[f64; N_STATE]; N_STATE],
}

impl Hessenberg {
    fn of(a: &Mat<f64>) -> Self {
        let n = N_STATE;
        let mut h = [[0.0; N_STATE]; N_STATE];
        for (i, row) in h.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = a[(i, j)];
            }
        }
        let mut q = [[0.0; N_STATE]; N_STATE];
        for (i, row) in q.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        let mut v = [0.0; N_STATE];
        for k in 0..n - 2 {
            let norm = (k + 1..n).map(|i| h[i][k] * h[i][k]).sum::<f64>().sqrt();
            if norm == 0.0 {
                continue;
            }
            let alpha = if h[k + 1][k] > 0.0 { -norm } else { norm };
            for i in 0..n {
                v[i] = if i > k { h[i][k] } else { 0.0 };
            }
            v[k + 1] -= alpha;
            let vv: f64 = (k + 1..n).map(|i| v[i] * v[i]).sum();
            if vv == 0.0 {
                continue;
            }
            let beta = 2.0 / vv;
            // H ← (I − β v vᵀ) H
            for j in 0..n {
                let s: f64 = (k + 1..n).map(|i| v[i] * h[i][j]).sum::<f64>() * beta;
                for i in k + 1..n {
                    h[i][j] -= s * v[i];
                }
            }
            // H ← H (I − β v vᵀ), Q ← Q (I − β v vᵀ)
            for row in h.iter_mut().chain(q.iter_mut()) {
                let s: f64 = (k + 1..n).map(|j| row[j] * v[j]).sum::<f64>() * beta;
                for j in k + 1..n {
                    row[j] -= s * v[j];
                }
            }
            for row in h.iter_mut().skip(k + 2) {
                row[k] = 0.0;
            }
        }
        Self { q, h }
    }

    /// The LU factors of iσ_k·I − H for σ_k = k·ω, k = 1 … `harmonics` (Gaussian
    /// elimination with partial pivoting between neighbouring rows), all harmonics side by
    /// side (harmonic-innermost, as their solves run).
    fn factor_shifted(&self, omega: f64, harmonics: usize) -> ShiftedLu {
        let n = N_STATE;
        let nh = harmonics;
        let at = |i: usize, j: usize| (i * n + j) * nh;
        // U starts as iσ − H (zero below the subdiagonal)
        let mut u_re = scratch(n * n * nh);
        let mut u_im = scratch(n * n * nh);
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                u_re[at(i, j)..at(i, j) + nh].fill(-self.h[i][j]);
            }
            for (k, v) in u_im[at(i, i)..at(i, i) + nh].iter_mut().enumerate() {
                *v = (k + 1) as f64 * omega;
            }
        }
        let mut f = ShiftedLu {
            nh,
            u_re: Vec::new(),
            u_im: Vec::new(),
            l_re: vec![0.0; n * nh],
            l_im: vec![0.0; n * nh],
            swap: vec![false; n * nh],
        };
        for r in 0..n - 1 {
            // the pivot of each harmonic: row r or r + 1, which differ from column r on
            for k in 0..nh {
                let (d, b) = (at(r, r) + k, at(r + 1, r) + k);
                let swap = u_re[b].abs() + u_im[b].abs() > u_re[d].abs() + u_im[d].abs();
                f.swap[r * nh + k] = swap;
                if swap {
                    for j in r..n {
                        u_re.swap(at(r, j) + k, at(r + 1, j) + k);
                        u_im.swap(at(r, j) + k, at(r + 1, j) + k);
                    }
                }
                let l = C(u_re[b], u_im[b]).div(C(u_re[d], u_im[d]));
                f.l_re[r * nh + k] = l.0;
                f.l_im[r * nh + k] = l.1;
            }
            let (l_re, l_im) = (&f.l_re[r * nh..][..nh], &f.l_im[r * nh..][..nh]);
            for j in r + 1..n {
                let (top, bottom) = (at(r, j), at(r + 1, j));
                let (head_re, tail_re) = u_re.split_at_mut(bottom);
                let (head_im, tail_im) = u_im.split_at_mut(bottom);
                let (t_re, t_im) = (&head_re[top..top + nh], &head_im[top..top + nh]);
                let (b_re, b_im) = (&mut tail_re[..nh], &mut tail_im[..nh]);
                for k in 0..nh {
                    b_re[k] -= l_re[k] * t_re[k] - l_im[k] * t_im[k];
                    b_im[k] -= l_re[k] * t_im[k] + l_im[k] * t_re[k];
                }
            }
        }
        // the diagonal inverted, for the back substitution
        for i in 0..n {
            for k in 0..nh {
                let x = at(i, i) + k;
                let inv = C(1.0, 0.0).div(C(u_re[x], u_im[x]));
                u_re[x] = inv.0;
                u_im[x] = inv.1;
            }
        }
        f.u_re = u_re;
        f.u_im = u_im;
        f
    }
}

thread_local! {
    /// Buffers of the factors kept between the points a thread solves: a fresh megabyte per
    /// point cost more in page faults (about 0.2 ms) than the factorisation itself.
    static SCRATCH: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A zeroed buffer of `len` values, from the thread's kept ones where it can.
fn scratch(len: usize) -> Vec<f64> {
    let mut v = SCRATCH.with(|s| s.borrow_mut().pop()).unwrap_or_default();
    v.clear();
    v.resize(len, 0.0);
    v
}

/// Returns a buffer to the thread's kept ones.
fn recycle(v: Vec<f64>) {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < 4 {
            s.push(v);
        }
    });
}

/// The factors of the shifted Hessenberg matrices of every harmonic: U (its diagonal
/// inverted), the multipliers and the row swaps of the elimination, each indexed
/// (row[, column]) × harmonic.
struct ShiftedLu {
    nh: usize,
    u_re: Vec<f64>,
    u_im: Vec<f64>,
    l_re: Vec<f64>,
    l_im: Vec<f64>,
    swap: Vec<bool>,
}

impl Drop for ShiftedLu {
    fn drop(&mut self) {
        recycle(std::mem::take(&mut self.u_re));
        recycle(std::mem::take(&mut self.u_im));
    }
}

impl ShiftedLu {
    /// Solves the factored systems in place, `b_re[r·nh + k]`, `b_im[…]` the right-hand side
    /// of harmonic k + 1.
    fn solve(&self, b_re: &mut [f64], b_im: &mut [f64]) {
        let (n, nh) = (N_STATE, self.nh);
        for r in 0..n - 1 {
            let (lo_re, hi_re) = b_re.split_at_mut((r + 1) * nh);
            let (lo_im, hi_im) = b_im.split_at_mut((r + 1) * nh);
            let (a_re, a_im) = (&mut lo_re[r * nh..], &mut lo_im[r * nh..]);
            let (c_re, c_im) = (&mut hi_re[..nh], &mut hi_im[..nh]);
            let (l_re, l_im) = (&self.l_re[r * nh..][..nh], &self.l_im[r * nh..][..nh]);
            let swap = &self.swap[r * nh..][..nh];
            for k in 0..nh {
                let (mut ar, mut ai, mut cr, mut ci) = (a_re[k], a_im[k], c_re[k], c_im[k]);
                if swap[k] {
                    (ar, ai, cr, ci) = (cr, ci, ar, ai);
                }
                a_re[k] = ar;
                a_im[k] = ai;
                c_re[k] = cr - (l_re[k] * ar - l_im[k] * ai);
                c_im[k] = ci - (l_re[k] * ai + l_im[k] * ar);
            }
        }
        for i in (0..n).rev() {
            let (lo_re, hi_re) = b_re.split_at_mut((i + 1) * nh);
            let (lo_im, hi_im) = b_im.split_at_mut((i + 1) * nh);
            let (t_re, t_im) = (&mut lo_re[i * nh..], &mut lo_im[i * nh..]);
            for j in i + 1..n {
                let (x_re, x_im) = (
                    &hi_re[(j - i - 1) * nh..][..nh],
                    &hi_im[(j - i - 1) * nh..][..nh],
                );
                let at = (i * n + j) * nh;
                let (u_re, u_im) = (&self.u_re[at..][..nh], &self.u_im[at..][..nh]);
                for k in 0..nh {
                    t_re[k] -= u_re[k] * x_re[k] - u_im[k] * x_im[k];
                    t_im[k] -= u_re[k] * x_im[k] + u_im[k] * x_re[k];
                }
            }
            let at = (i * n + i) * nh;
            let (u_re, u_im) = (&self.u_re[at..][..nh], &self.u_im[at..][..nh]);
            for k in 0..nh {
                let (r, m) = (t_re[k], t_im[k]);
                t_re[k] = r * u_re[k] - m * u_im[k];
                t_im[k] = r * u_im[k] + m * u_re[k];
            }
        }
    }
}

/// Lanes of the motion's samples: lane i is state value i (padded).
const LANES: usize = 32;

/// Lanes of the residual's samples: lane l holds state values 2l (re) and 2l + 1 (im).
const PAIRS: usize = N_STATE.div_ceil(2);

/// `L` complex signals of one length, sample-major: `re[j][i]`, `im[j][i]`.
struct Signals<const L: usize> {
    re: Vec<[f64; L]>,
    im: Vec<[f64; L]>,
}

impl<const L: usize> Signals<L> {
    fn zeros(len: usize) -> Self {
        Self {
            re: vec![[0.0; L]; len],
            im: vec![[0.0; L]; len],
        }
    }

    /// In-place radix-2 FFT of every lane, sign −1 (forward) or +1 (`inverse`, unscaled);
    /// `cos`/`sin` hold cos, sin of 2πm/len for m < len/2.
    fn fft(&mut self, inverse: bool, cos: &[f64], sin: &[f64]) {
        let len = self.re.len();
        let bits = len.trailing_zeros();
        for j in 0..len {
            let r = j.reverse_bits() >> (usize::BITS - bits);
            if r > j {
                self.re.swap(j, r);
                self.im.swap(j, r);
            }
        }
        let sign = if inverse { 1.0 } else { -1.0 };
        let mut half = 1;
        while half < len {
            let stride = len / (2 * half);
            for (block_re, block_im) in self
                .re
                .chunks_exact_mut(2 * half)
                .zip(self.im.chunks_exact_mut(2 * half))
            {
                let (lo_re, hi_re) = block_re.split_at_mut(half);
                let (lo_im, hi_im) = block_im.split_at_mut(half);
                for m in 0..half {
                    let (wr, wi) = (cos[m * stride], sign * sin[m * stride]);
                    let (ar, ai) = (&mut lo_re[m], &mut lo_im[m]);
                    let (br, bi) = (&mut hi_re[m], &mut hi_im[m]);
                    for i in 0..L {
                        let tr = wr * br[i] - wi * bi[i];
                        let ti = wr * bi[i] + wi * br[i];
                        br[i] = ar[i] - tr;
                        bi[i] = ai[i] - ti;
                        ar[i] += tr;
                        ai[i] += ti;
                    }
                }
            }
            half *= 2;
        }
    }
}

/// The fixed parts of one point's harmonic balance: the samples, the rigid rotation, the
/// operators of the mean and of each harmonic.
struct Balance<'a> {
    d: &'a Derived<f64>,
    y0: &'a State<f64>,
    /// S samples a period, harmonics k = 1 … S/2 − 1.
    s: usize,
    harmonics: usize,
    /// ω = 2π/T_p and the sample spacing T_p/S.
    omega: f64,
    dt: f64,
    /// The rigid rotation's rates.
    rate: State<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// −Ā with its η row replaced by η + θ1, factored.
    mean: PartialPivLu<f64>,
    /// Ā = Q·H·Qᵀ: Q and Qᵀ, and the factors of iσ_k − H.
    q: Mat<f64>,
    qt: Mat<f64>,
    factors: ShiftedLu,
    /// The side of the backlash the teeth are on at `y0` (1, −1, or 0 apart), and b.
    side: i8,
    half_backlash: f64,
}

impl<'a> Balance<'a> {
    fn new(d: &'a Derived<f64>, period: &Period, y0: &'a State<f64>, a: &Mat<f64>) -> Self {
        use idx::*;
        let s = (SAMPLES_PER_REVOLUTION * period.revolutions as usize).next_power_of_two();
        let omega = std::f64::consts::TAU / period.period_s;
        let gear_speed = d.omega * d.lambda_p / d.lambda_g;
        let mut rate = [0.0; N_STATE];
        for i in [THETA1, THETA3, THETA5, THETA_P] {
            rate[i] = d.omega;
        }
        for i in [THETA_G, THETA_L, THETA_R] {
            rate[i] = gear_speed;
        }
        let (sin, cos): (Vec<f64>, Vec<f64>) = (0..s / 2)
            .map(|m| (std::f64::consts::TAU * m as f64 / s as f64).sin_cos())
            .unzip();
        let mut mean = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| -a[(i, j)]);
        for j in 0..N_STATE {
            mean[(ETA, j)] = 0.0;
        }
        mean[(ETA, ETA)] = 1.0;
        mean[(ETA, THETA1)] = 1.0;
        let hess = Hessenberg::of(a);
        let q = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| hess.q[i][j]);
        let mut dy = [0.0; N_STATE];
        let mut balance = Self {
            d,
            y0,
            s,
            harmonics: s / 2 - 1,
            omega,
            dt: period.period_s / s as f64,
            rate,
            cos,
            sin,
            mean: mean.partial_piv_lu(),
            qt: q.transpose().to_owned(),
            q,
            factors: hess.factor_shifted(omega, s / 2 - 1),
            side: 0,
            half_backlash: d.half_backlash,
        };
        balance.side = balance.contact(rhs(d, 0.0, y0, &mut dy).mesh_disp);
        balance
    }

    /// Which side of the backlash a mesh displacement `x` is on: the driving flank (1), the
    /// back flank (−1), or apart (0).
    fn contact(&self, x: f64) -> i8 {
        let b = self.half_backlash;
        i8::from(x > b) - i8::from(x < -b)
    }

    /// The harmonics R_k (k = 0 … harmonics; `r_re[k]`, `r_im[k]`, scaled by 1/S) of the
    /// residual along the trial motion `motion` (samples z + i·z'/ω), and the motion's
    /// closest approach to the backlash's edge as a share of its mean distance from it;
    /// `None` where the teeth leave their flank.
    fn residual(
        &self,
        motion: &Signals<LANES>,
        packed: &mut Signals<PAIRS>,
        r_re: &mut [[f64; N_STATE]],
        r_im: &mut [[f64; N_STATE]],
    ) -> Option<f64> {
        let (mut closest, mut sum) = (f64::INFINITY, 0.0);
        let mut dy = [0.0; N_STATE];
        for j in 0..self.s {
            let t = self.dt * j as f64;
            let (x_re, x_im) = (&motion.re[j], &motion.im[j]);
            let y: State<f64> = std::array::from_fn(|i| self.y0[i] + self.rate[i] * t + x_re[i]);
            let aux = rhs(self.d, t, &y, &mut dy);
            if self.contact(aux.mesh_disp) != self.side {
                // the teeth leave the flank of the initial condition: the averaged model,
                // linearised there, does not describe the motion
                return None;
            }
            let margin = f64::from(self.side) * aux.mesh_disp - self.half_backlash;
            closest = closest.min(margin);
            sum += margin;
            let r: State<f64> =
                std::array::from_fn(|i| dy[i] - self.rate[i] - self.omega * x_im[i]);
            for l in 0..PAIRS {
                packed.re[j][l] = r[2 * l];
                packed.im[j][l] = r.get(2 * l + 1).copied().unwrap_or(0.0);
            }
        }
        packed.fft(false, &self.cos, &self.sin);
        // two real signals a + i·b: A_k = (X_k + conj X_(S−k))/2, B_k = (X_k − conj X_(S−k))/2i
        let scale = 0.5 / self.s as f64;
        for k in 0..=self.harmonics {
            let m = (self.s - k) % self.s;
            for l in 0..PAIRS {
                let (xr, xi) = (packed.re[k][l], packed.im[k][l]);
                let (yr, yi) = (packed.re[m][l], packed.im[m][l]);
                r_re[k][2 * l] = (xr + yr) * scale;
                r_im[k][2 * l] = (xi - yi) * scale;
                if 2 * l + 1 < N_STATE {
                    r_re[k][2 * l + 1] = (xi + yi) * scale;
                    r_im[k][2 * l + 1] = (yr - xr) * scale;
                }
            }
        }
        let mean = sum / self.s as f64;
        Some(if self.side == 0 {
            f64::INFINITY
        } else {
            closest / mean
        })
    }

    /// Adds to the harmonics `z_re`, `z_im` the corrections (ikω·I − Ā)⁻¹·R_k of the residual's
    /// harmonics; returns the correction of the start z(0).
    fn correct(
        &self,
        r_re: &[[f64; N_STATE]],
        r_im: &[[f64; N_STATE]],
        z_re: &mut [[f64; N_STATE]],
        z_im: &mut [[f64; N_STATE]],
    ) -> State<f64> {
        let nh = self.harmonics;
        let mut correction = [0.0; N_STATE];
        let mut r0 = Mat::<f64>::from_fn(N_STATE, 1, |i, _| r_re[0][i]);
        r0[(idx::ETA, 0)] = 0.0;
        let dz0 = self.mean.solve(&r0);
        for i in 0..N_STATE {
            z_re[0][i] += dz0[(i, 0)];
            correction[i] += dz0[(i, 0)];
        }
        let spectra = Mat::<f64>::from_fn(N_STATE, 2 * nh, |i, c| {
            if c < nh {
                r_re[c + 1][i]
            } else {
                r_im[c - nh + 1][i]
            }
        });
        let rotated = &self.qt * &spectra;
        let mut b_re: Vec<f64> = (0..N_STATE * nh)
            .map(|x| rotated[(x / nh, x % nh)])
            .collect();
        let mut b_im: Vec<f64> = (0..N_STATE * nh)
            .map(|x| rotated[(x / nh, nh + x % nh)])
            .collect();
        self.factors.solve(&mut b_re, &mut b_im);
        let solved = Mat::<f64>::from_fn(N_STATE, 2 * nh, |r, c| {
            if c < nh {
                b_re[r * nh + c]
            } else {
                b_im[r * nh + c - nh]
            }
        });
        let dz = &self.q * &solved;
        for k in 1..=nh {
            for i in 0..N_STATE {
                let (re, im) = (dz[(i, k - 1)], dz[(i, nh + k - 1)]);
                z_re[k][i] += re;
                z_im[k][i] += im;
                correction[i] += 2.0 * re;
            }
        }
        correction
    }

    /// The trial motion of the harmonics `z_re`, `z_im`: samples z + i·z'/ω, whose harmonics
    /// are Z_k·(1 − k) for signed k (Z_(−k) = conj Z_k).
    fn synthesize(
        &self,
        z_re: &[[f64; N_STATE]],
        z_im: &[[f64; N_STATE]],
        motion: &mut Signals<LANES>,
    ) {
        for (r, i) in motion.re.iter_mut().zip(motion.im.iter_mut()) {
            *r = [0.0; LANES];
            *i = [0.0; LANES];
        }
        motion.re[0][..N_STATE].copy_from_slice(&z_re[0]);
        for k in 1..=self.harmonics {
            let kf = k as f64;
            for i in 0..N_STATE {
                let (re, im) = (z_re[k][i], z_im[k][i]);
                motion.re[k][i] = re * (1.0 - kf);
                motion.im[k][i] = im * (1.0 - kf);
                motion.re[self.s - k][i] = re * (1.0 + kf);
                motion.im[self.s - k][i] = -im * (1.0 + kf);
            }
        }
        motion.fft(true, &self.cos, &self.sin);
    }
}

/// The harmonic-balance start of the search for the point `d` (module docs), from the averaged
/// Jacobian `a` about the rigid rotation from `y0` (the initial condition of §7); `None` when
/// the iteration does not converge, leaves the finite numbers, takes the teeth off their
/// flank, or ends on an orbit within `MIN_MARGIN` of separating them.
pub fn harmonic_start(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    a: &Mat<f64>,
) -> Option<State<f64>> {
    use idx::*;
    let balance = Balance::new(d, period, y0, a);
    let (s, nh) = (balance.s, balance.harmonics);
    let mut motion = Signals::<LANES>::zeros(s);
    let mut packed = Signals::<PAIRS>::zeros(s);
    let (mut r_re, mut r_im) = (vec![[0.0; N_STATE]; nh + 1], vec![[0.0; N_STATE]; nh + 1]);
    let (mut z_re, mut z_im) = (vec![[0.0; N_STATE]; nh + 1], vec![[0.0; N_STATE]; nh + 1]);
    let mut last = f64::INFINITY;
    let mut closest = f64::INFINITY;
    for _ in 0..MAX_ITERATIONS {
        closest = balance.residual(&motion, &mut packed, &mut r_re, &mut r_im)?;
        let correction = balance.correct(&r_re, &r_im, &mut z_re, &mut z_im);
        let size = weighted_norm(&correction);
        if !size.is_finite() || size > MAX_RATIO * last {
            return None;
        }
        last = size;
        balance.synthesize(&z_re, &z_im, &mut motion);
        if size <= CONVERGED {
            break;
        }
    }
    if closest < MIN_MARGIN {
        // the orbit all but separates the teeth: near there the true map may have an
        // attractor other than this orbit, which the steps would converge to all the same
        return None;
    }
    let mut start: State<f64> = std::array::from_fn(|i| y0[i] + motion.re[0][i]);
    // η + θ1 exactly as at the initial condition
    start[ETA] = y0[ETA] + y0[THETA1] - start[THETA1];
    start.iter().all(|v| v.is_finite()).then_some(start)
}
