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
//! harmonics are reduced to the 15 positions (`Harmonics`: q' = v and η' = Ω − v₁ are
//! solved by hand), one 15 × 15 complex system per harmonic, factored once and solved for all
//! harmonics side by side. The right-hand side is sampled four times at once, in the lanes of
//! the batch kernels, and the whole iteration runs compiled for AVX2 and FMA where the CPU has
//! them, to the same bits as the baseline build. Where the iteration does not
//! converge, or the trial motion takes the teeth off the flank they touch at the initial
//! condition (rattle, back-flank contact: the averaged model linearised there does not hold),
//! there is no start, and the search begins at the initial condition as before; so too where
//! the orbit found brings the teeth within `MIN_MARGIN` of separating (a rattling point
//! whose attractor is an invariant circle otherwise ended `ok` on the unstable period-1 orbit
//! inside it, which the start had put the quasi-Newton steps next to).

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;

use crate::driveline::{idx, pack_sets, rhs, rigid_rotation_rates, Derived, State, N_DOF, N_STATE};
use crate::lanes::{F64x, Lanes, SimdWidth};
use crate::motion::weighted_norm;
use crate::period::Period;

/// Samples per shaft revolution (S = this × q, rounded up to a power of two): harmonics up to
/// order 63 of the shaft, which the mesh order's sidebands reach (with 40 the start is 100×
/// further from the orbit).
const SAMPLES_PER_REVOLUTION: usize = 128;

/// Most iterations (about eight reach the floor of the continuous orbit).
const MAX_ITERATIONS: usize = 10;

/// A correction of the start below this weighted norm ends the iteration \[-\]: on the main
/// job 1e-3 (8 or 9 iterations) puts every point's first window close enough for the second
/// to confirm it, 8,000 RK4 steps a point; 2e-3 left 8,036, 4e-3 8,356 (AVX2, one thread:
/// 7.0, 7.1 and 7.3 s).
const CONVERGED: f64 = 1e-3;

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

/// Degrees of freedom: the state is their positions q, then their rates v = q', then η.
const DOF: usize = N_DOF;

/// Harmonics are stored (and solved) in rows of a whole number of this many, those past the
/// last of the balance with a zero right-hand side: the harmonics' loops then run on whole
/// vectors.
const BLOCK: usize = 8;

/// The operators of the harmonics k ≥ 1, reduced to the positions (docs/model.md §7b, *The
/// start*). Of the averaged Jacobian Ā only its rate rows are used, Ā_vq, Ā_vv and Ā_vη; its
/// other rows are exactly q' = v and η' = Ω − v₁, which the reduction solves by hand:
///
///   Z_v = iσ·Z_q − R_q,     Z_η = (R_η − Z_v1)/(iσ),
///   K_σ·Z_q = R_v + (iσ − Ā_vv)·R_q + Ā_vη·(R_η + R_q1)/(iσ),
///   K_σ = −σ²·I − iσ·Ā_vv − Ā_vq + Ā_vη·e₁ᵀ,
///
/// σ = kω; a 15 × 15 complex system a harmonic instead of the 31 × 31 one of (iσ − Ā).
struct Harmonics {
    /// Harmonics stored (≥ the balance's, a multiple of `BLOCK`).
    stride: usize,
    /// σ_k = (k + 1)·ω and 1/σ_k, k < stride.
    sigma: Vec<f64>,
    inv_sigma: Vec<f64>,
    /// Ā_vv and Ā_vη.
    avv: [[f64; DOF]; DOF],
    ave: [f64; DOF],
    /// The LU factors of every K_σ, entry (i, j) of harmonic k at `(i·DOF + j)·stride + k`:
    /// L below the diagonal (unit diagonal), U on and above it with its diagonal inverted.
    lu_re: Vec<f64>,
    lu_im: Vec<f64>,
    /// The row of the right-hand side that goes to row i for harmonic k, at `i·stride + k`.
    order: Vec<u8>,
}

impl Drop for Harmonics {
    fn drop(&mut self) {
        recycle(std::mem::take(&mut self.lu_re));
        recycle(std::mem::take(&mut self.lu_im));
    }
}

impl Harmonics {
    /// Factors K_σ of the averaged Jacobian `a` for σ = kω, k = 1 … `harmonics`: Gaussian
    /// elimination with partial pivoting, every harmonic side by side.
    #[inline(always)]
    fn new(a: &Mat<f64>, omega: f64, harmonics: usize) -> Self {
        let stride = harmonics.next_multiple_of(BLOCK);

        let sigma: Vec<f64> = (1..=stride).map(|k| k as f64 * omega).collect();
        let inv_sigma = sigma.iter().map(|s| 1.0 / s).collect();
        let avv = std::array::from_fn(|i| std::array::from_fn(|j| a[(DOF + i, DOF + j)]));
        let ave = std::array::from_fn(|i| a[(DOF + i, idx::ETA)]);
        let at = |i: usize, j: usize| (i * DOF + j) * stride;
        // every entry is written here, so the kept buffers need no zeroing
        let mut re = scratch(DOF * DOF * stride);
        let mut im = scratch(DOF * DOF * stride);
        for i in 0..DOF {
            for j in 0..DOF {
                let stiffness =
                    -a[(DOF + i, j)] + if j == 0 { a[(DOF + i, idx::ETA)] } else { 0.0 };
                let (k_re, k_im) = (&mut re[at(i, j)..][..stride], &mut im[at(i, j)..][..stride]);
                let damping = a[(DOF + i, DOF + j)];
                for ((r, m), s) in k_re.iter_mut().zip(k_im.iter_mut()).zip(&sigma) {
                    *r = if i == j { stiffness - s * s } else { stiffness };
                    *m = -s * damping;
                }
            }
        }
        // the rows' order after the swaps, per harmonic (row indices as f64, so that the
        // comparisons and blends below run on whole vectors)
        let mut order: Vec<f64> = (0..DOF * stride).map(|x| (x / stride) as f64).collect();
        let (mut pivot, mut best) = (vec![0.0; stride], vec![0.0; stride]);
        for c in 0..DOF {
            best.fill(-1.0);
            for r in c..DOF {
                let (k_re, k_im) = (&re[at(r, c)..][..stride], &im[at(r, c)..][..stride]);
                for (((p, b), x), y) in pivot.iter_mut().zip(best.iter_mut()).zip(k_re).zip(k_im) {
                    let size = x.abs() + y.abs();
                    let better = size > *b;
                    *p = if better { r as f64 } else { *p };
                    *b = if better { size } else { *b };
                }
            }
            // whole rows swapped (the multipliers of earlier columns with them), as the solve
            // permutes its right-hand side once, first; harmonic by harmonic, since most keep
            // their diagonal pivot
            for (k, &p) in pivot.iter().enumerate() {
                let p = p as usize;
                if p != c {
                    order.swap(c * stride + k, p * stride + k);
                    for j in 0..DOF {
                        re.swap(at(c, j) + k, at(p, j) + k);
                        im.swap(at(c, j) + k, at(p, j) + k);
                    }
                }
            }
            // the pivot inverted in place, the multipliers below it, the rows below reduced
            let (d_re, d_im) = (at(c, c), at(c, c));
            for k in 0..stride {
                let (x, y) = (re[d_re + k], im[d_im + k]);
                let n = x.mul_add(x, y * y);
                re[d_re + k] = x / n;
                im[d_im + k] = -y / n;
            }
            for r in c + 1..DOF {
                // rows c (above) and r (the multiplier of column c, then the rest)
                let (top_re, row_re) = re.split_at_mut(at(r, 0));
                let (top_im, row_im) = im.split_at_mut(at(r, 0));
                let (u_re, u_im) = (
                    &top_re[at(c, 0)..at(c + 1, 0)],
                    &top_im[at(c, 0)..at(c + 1, 0)],
                );
                let (l_re, rest_re) = row_re[..DOF * stride].split_at_mut((c + 1) * stride);
                let (l_im, rest_im) = row_im[..DOF * stride].split_at_mut((c + 1) * stride);
                let (l_re, l_im) = (&mut l_re[c * stride..], &mut l_im[c * stride..]);
                let (d_re, d_im) = (&u_re[c * stride..][..stride], &u_im[c * stride..][..stride]);
                for (((x, y), u), v) in l_re.iter_mut().zip(l_im.iter_mut()).zip(d_re).zip(d_im) {
                    (*x, *y) = (x.mul_add(*u, -(*y * v)), x.mul_add(*v, *y * u));
                }
                for j in c + 1..DOF {
                    let (u_re, u_im) =
                        (&u_re[j * stride..][..stride], &u_im[j * stride..][..stride]);
                    let at_j = (j - c - 1) * stride;
                    let (x_re, x_im) = (
                        &mut rest_re[at_j..][..stride],
                        &mut rest_im[at_j..][..stride],
                    );
                    for k in 0..stride {
                        let (lr, li, ur, ui) = (l_re[k], l_im[k], u_re[k], u_im[k]);
                        x_re[k] = (-lr).mul_add(ur, li.mul_add(ui, x_re[k]));
                        x_im[k] = (-lr).mul_add(ui, (-li).mul_add(ur, x_im[k]));
                    }
                }
            }
        }
        Self {
            stride,
            sigma,
            inv_sigma,
            avv,
            ave,
            lu_re: re,
            lu_im: im,
            order: order.iter().map(|&r| r as u8).collect(),
        }
    }

    /// The solution Z_k (k ≥ 1) of (iσ_k − Ā)·Z_k = R_k for every harmonic, `r` and `z` as in
    /// [`Spectrum`] (`z` overwritten).
    #[inline(always)]
    fn solve(&self, r: &Spectrum, z: &mut Spectrum) {
        let n = self.stride;
        let row = |i: usize| i * n..(i + 1) * n;
        let at = |i: usize, j: usize| (i * DOF + j) * n;
        let (q_re, q_im) = (&r.re[..DOF * n], &r.im[..DOF * n]);
        let (e_re, e_im) = (&r.re[row(idx::ETA)], &r.im[row(idx::ETA)]);
        // z's position rows take Z_q, its rate rows first hold the right-hand sides
        let (x_re, b_re) = z.re.split_at_mut(DOF * n);
        let (x_im, b_im) = z.im.split_at_mut(DOF * n);
        let (q1_re, q1_im) = (&q_re[row(idx::THETA1)], &q_im[row(idx::THETA1)]);
        for i in 0..DOF {
            let (v_re, v_im) = (&r.re[row(DOF + i)], &r.im[row(DOF + i)]);
            let (out_re, out_im) = (&mut b_re[row(i)], &mut b_im[row(i)]);
            let (rq_re, rq_im) = (&q_re[row(i)], &q_im[row(i)]);
            let ave = self.ave[i];
            for k in 0..n {
                // R_v + iσ·R_q + Ā_vη·(R_η + R_q1)/(iσ)
                let (g_re, g_im) = (e_re[k] + q1_re[k], e_im[k] + q1_im[k]);
                let w = ave * self.inv_sigma[k];
                out_re[k] = w.mul_add(g_im, (-self.sigma[k]).mul_add(rq_im[k], v_re[k]));
                out_im[k] = (-w).mul_add(g_re, self.sigma[k].mul_add(rq_re[k], v_im[k]));
            }
            for (j, a) in self.avv[i].iter().enumerate() {
                // − Ā_vv·R_q
                let (s_re, s_im) = (&q_re[row(j)], &q_im[row(j)]);
                for k in 0..n {
                    out_re[k] = (-a).mul_add(s_re[k], out_re[k]);
                    out_im[k] = (-a).mul_add(s_im[k], out_im[k]);
                }
            }
        }
        // K_σ·Z_q = that: the rows permuted, then L, then U
        for (x, b) in [(&mut *x_re, &*b_re), (&mut *x_im, &*b_im)] {
            for (x_row, order) in x.chunks_exact_mut(n).zip(self.order.chunks_exact(n)) {
                for (k, (x, &o)) in x_row.iter_mut().zip(order).enumerate() {
                    *x = b[usize::from(o) * n + k];
                }
            }
        }
        // row by row, a block of harmonics at a time, the row's sum kept in registers (the
        // same operations in the same order as column by column)
        for r in 1..DOF {
            let (done_re, rest_re) = x_re.split_at_mut(r * n);
            let (done_im, rest_im) = x_im.split_at_mut(r * n);
            for b0 in (0..n).step_by(BLOCK) {
                let mut y_re: [f64; BLOCK] = rest_re[b0..b0 + BLOCK].try_into().unwrap();
                let mut y_im: [f64; BLOCK] = rest_im[b0..b0 + BLOCK].try_into().unwrap();
                for c in 0..r {
                    let l_re = &self.lu_re[at(r, c) + b0..][..BLOCK];
                    let l_im = &self.lu_im[at(r, c) + b0..][..BLOCK];
                    let (t_re, t_im) = (
                        &done_re[c * n + b0..][..BLOCK],
                        &done_im[c * n + b0..][..BLOCK],
                    );
                    for k in 0..BLOCK {
                        y_re[k] = (-l_re[k]).mul_add(t_re[k], l_im[k].mul_add(t_im[k], y_re[k]));
                        y_im[k] = (-l_re[k]).mul_add(t_im[k], (-l_im[k]).mul_add(t_re[k], y_im[k]));
                    }
                }
                rest_re[b0..b0 + BLOCK].copy_from_slice(&y_re);
                rest_im[b0..b0 + BLOCK].copy_from_slice(&y_im);
            }
        }
        for i in (0..DOF).rev() {
            let (upper_re, solved_re) = x_re.split_at_mut((i + 1) * n);
            let (upper_im, solved_im) = x_im.split_at_mut((i + 1) * n);
            for b0 in (0..n).step_by(BLOCK) {
                let mut y_re: [f64; BLOCK] = upper_re[i * n + b0..][..BLOCK].try_into().unwrap();
                let mut y_im: [f64; BLOCK] = upper_im[i * n + b0..][..BLOCK].try_into().unwrap();
                for j in i + 1..DOF {
                    let u_re = &self.lu_re[at(i, j) + b0..][..BLOCK];
                    let u_im = &self.lu_im[at(i, j) + b0..][..BLOCK];
                    let at_j = (j - i - 1) * n + b0;
                    let (s_re, s_im) = (&solved_re[at_j..][..BLOCK], &solved_im[at_j..][..BLOCK]);
                    for k in 0..BLOCK {
                        y_re[k] = (-u_re[k]).mul_add(s_re[k], u_im[k].mul_add(s_im[k], y_re[k]));
                        y_im[k] = (-u_re[k]).mul_add(s_im[k], (-u_im[k]).mul_add(s_re[k], y_im[k]));
                    }
                }
                let u_re = &self.lu_re[at(i, i) + b0..][..BLOCK];
                let u_im = &self.lu_im[at(i, i) + b0..][..BLOCK];
                for k in 0..BLOCK {
                    let (r, m) = (y_re[k], y_im[k]);
                    upper_re[i * n + b0 + k] = r.mul_add(u_re[k], -(m * u_im[k]));
                    upper_im[i * n + b0 + k] = r.mul_add(u_im[k], m * u_re[k]);
                }
            }
        }
        // Z_v = iσ·Z_q − R_q, Z_η = (R_η − Z_v1)/(iσ) = (b − ia)/σ for R_η − Z_v1 = a + ib
        for i in 0..DOF {
            let (zq_re, zq_im) = (&x_re[row(i)], &x_im[row(i)]);
            let (rq_re, rq_im) = (&q_re[row(i)], &q_im[row(i)]);
            let (zv_re, zv_im) = (&mut b_re[row(i)], &mut b_im[row(i)]);
            for k in 0..n {
                zv_re[k] = (-self.sigma[k]).mul_add(zq_im[k], -rq_re[k]);
                zv_im[k] = self.sigma[k].mul_add(zq_re[k], -rq_im[k]);
            }
        }
        let (zv, ze) = (b_re.split_at_mut(DOF * n), b_im.split_at_mut(DOF * n));
        for k in 0..n {
            let (a, b) = (e_re[k] - zv.0[k], e_im[k] - ze.0[k]);
            zv.1[k] = b * self.inv_sigma[k];
            ze.1[k] = -a * self.inv_sigma[k];
        }
    }
}

thread_local! {
    /// Buffers of the factors kept between the points a thread solves: fresh buffers each
    /// point cost more in page faults than the factorisation itself.
    static SCRATCH: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A buffer of `len` values, from the thread's kept ones where it can; its contents are
/// whatever they were (the caller writes every entry).
fn scratch(len: usize) -> Vec<f64> {
    let mut v = SCRATCH.with(|s| s.borrow_mut().pop()).unwrap_or_default();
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
    #[inline(always)]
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
        // the first two stages at once: 4-point transforms, whose twiddles are 1 and ∓i
        for (re, im) in self.re.chunks_exact_mut(4).zip(self.im.chunks_exact_mut(4)) {
            for i in 0..L {
                let (a0r, a0i) = (re[0][i] + re[1][i], im[0][i] + im[1][i]);
                let (a1r, a1i) = (re[0][i] - re[1][i], im[0][i] - im[1][i]);
                let (a2r, a2i) = (re[2][i] + re[3][i], im[2][i] + im[3][i]);
                // (x2 − x3)·(±i)
                let (a3r, a3i) = (-sign * (im[2][i] - im[3][i]), sign * (re[2][i] - re[3][i]));
                (re[0][i], im[0][i]) = (a0r + a2r, a0i + a2i);
                (re[2][i], im[2][i]) = (a0r - a2r, a0i - a2i);
                (re[1][i], im[1][i]) = (a1r + a3r, a1i + a3i);
                (re[3][i], im[3][i]) = (a1r - a3r, a1i - a3i);
            }
        }
        let mut half = 4;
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

/// The harmonics of a state's motion or residual: the mean (k = 0, real) and k = 1 … nh,
/// state-major and harmonic-innermost (`re[i·nh + k − 1]`), as the harmonics' solves run.
struct Spectrum {
    mean: State<f64>,
    re: Vec<f64>,
    im: Vec<f64>,
}

impl Spectrum {
    fn zeros(nh: usize) -> Self {
        Self {
            mean: [0.0; N_STATE],
            re: vec![0.0; N_STATE * nh],
            im: vec![0.0; N_STATE * nh],
        }
    }

    /// `self ← self + other`.
    #[inline(always)]
    fn add(&mut self, other: &Spectrum) {
        for (x, y) in self.mean.iter_mut().zip(&other.mean) {
            *x += y;
        }
        for (x, y) in self
            .re
            .iter_mut()
            .zip(&other.re)
            .chain(self.im.iter_mut().zip(&other.im))
        {
            *x += y;
        }
    }
}

/// The fixed parts of one point's harmonic balance: the samples, the rigid rotation, the
/// operators of the mean and of each harmonic. The right-hand side is sampled `V::LANES`
/// times at once.
struct Balance<V: Lanes> {
    d: Derived<V>,
    y0: State<f64>,
    /// S samples a period, harmonics k = 1 … S/2 − 1, stored in rows of `stride`.
    s: usize,
    harmonics: usize,
    stride: usize,
    /// ω = 2π/T_p and the sample spacing T_p/S.
    omega: f64,
    dt: f64,
    /// The rigid rotation's rates.
    rate: State<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// −Ā with its η row replaced by η + θ1, factored.
    mean: PartialPivLu<f64>,
    /// The operators of the harmonics k ≥ 1.
    operators: Harmonics,
    /// The side of the backlash the teeth are on at `y0` (1, −1, or 0 apart), and b.
    side: i8,
    half_backlash: f64,
}

impl<V: Lanes> Balance<V> {
    #[inline(always)]
    fn new(d: &Derived<f64>, period: &Period, y0: &State<f64>, a: &Mat<f64>) -> Self {
        use idx::*;
        let s = (SAMPLES_PER_REVOLUTION * period.revolutions as usize).next_power_of_two();
        let omega = std::f64::consts::TAU / period.period_s;
        let (sin, cos): (Vec<f64>, Vec<f64>) = (0..s / 2)
            .map(|m| (std::f64::consts::TAU * m as f64 / s as f64).sin_cos())
            .unzip();
        let mut mean = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| -a[(i, j)]);
        for j in 0..N_STATE {
            mean[(ETA, j)] = 0.0;
        }
        mean[(ETA, ETA)] = 1.0;
        mean[(ETA, THETA1)] = 1.0;
        let operators = Harmonics::new(a, omega, s / 2 - 1);
        let mut dy = [0.0; N_STATE];
        let side = rhs(d, 0.0, y0, &mut dy).mesh_disp;
        let mut balance = Self {
            d: pack_sets(&[*d]),
            y0: *y0,
            s,
            harmonics: s / 2 - 1,
            stride: operators.stride,
            omega,
            dt: period.period_s / s as f64,
            rate: rigid_rotation_rates(d),
            cos,
            sin,
            mean: mean.partial_piv_lu(),
            operators,
            side: 0,
            half_backlash: d.half_backlash,
        };
        balance.side = balance.contact(side);
        balance
    }

    /// Which side of the backlash a mesh displacement `x` is on: the driving flank (1), the
    /// back flank (−1), or apart (0).
    #[inline(always)]
    fn contact(&self, x: f64) -> i8 {
        let b = self.half_backlash;
        i8::from(x > b) - i8::from(x < -b)
    }

    /// The harmonics R_k (k = 0 … harmonics, scaled by 1/S) of the residual along the trial
    /// motion `motion` (samples z + i·z'/ω), and the motion's closest approach to the
    /// backlash's edge as a share of its mean distance from it; `None` where the teeth leave
    /// their flank.
    #[inline(always)]
    fn residual(
        &self,
        motion: &Signals<LANES>,
        packed: &mut Signals<PAIRS>,
        out: &mut Spectrum,
    ) -> Option<f64> {
        let (mut closest, mut sum) = (f64::INFINITY, 0.0);
        let mut dy = [V::splat(0.0); N_STATE];
        for j0 in (0..self.s).step_by(V::LANES) {
            let t = |l: usize| self.dt * (j0 + l) as f64;
            let y: State<V> = std::array::from_fn(|i| {
                V::from_fn(|l| self.y0[i] + self.rate[i] * t(l) + motion.re[j0 + l][i])
            });
            let aux = rhs(&self.d, V::from_fn(t), &y, &mut dy);
            for l in 0..V::LANES {
                let (j, mesh_disp) = (j0 + l, aux.mesh_disp.lane(l));
                if self.contact(mesh_disp) != self.side {
                    // the teeth leave the flank of the initial condition: the averaged model,
                    // linearised there, does not describe the motion
                    return None;
                }
                let margin = f64::from(self.side) * mesh_disp - self.half_backlash;
                closest = closest.min(margin);
                sum += margin;
                let x_im = &motion.im[j];
                let r: State<f64> =
                    std::array::from_fn(|i| dy[i].lane(l) - self.rate[i] - self.omega * x_im[i]);
                for p in 0..PAIRS {
                    packed.re[j][p] = r[2 * p];
                    packed.im[j][p] = r.get(2 * p + 1).copied().unwrap_or(0.0);
                }
            }
        }
        packed.fft(false, &self.cos, &self.sin);
        // two real signals a + i·b: A_k = (X_k + conj X_(S−k))/2, B_k = (X_k − conj X_(S−k))/2i
        let (scale, nh, stride) = (0.5 / self.s as f64, self.harmonics, self.stride);
        for p in 0..PAIRS {
            let (xr, xi) = (packed.re[0][p], packed.im[0][p]);
            out.mean[2 * p] = (xr + xr) * scale;
            if 2 * p + 1 < N_STATE {
                out.mean[2 * p + 1] = (xi + xi) * scale;
            }
        }
        for k in 1..=nh {
            let m = self.s - k;
            for p in 0..PAIRS {
                let (xr, xi) = (packed.re[k][p], packed.im[k][p]);
                let (yr, yi) = (packed.re[m][p], packed.im[m][p]);
                let at = 2 * p * stride + k - 1;
                out.re[at] = (xr + yr) * scale;
                out.im[at] = (xi - yi) * scale;
                if 2 * p + 1 < N_STATE {
                    out.re[at + stride] = (xi + yi) * scale;
                    out.im[at + stride] = (yr - xr) * scale;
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

    /// The corrections `step` = (ikω·I − Ā)⁻¹·R_k of the residual's harmonics `r` (the mean's
    /// with the η row replaced by the conservation of η + θ1); returns the correction of the
    /// start z(0) they make.
    #[inline(always)]
    fn correct(&self, r: &Spectrum, step: &mut Spectrum) -> State<f64> {
        let (nh, stride) = (self.harmonics, self.stride);
        let mut r0 = Mat::<f64>::from_fn(N_STATE, 1, |i, _| r.mean[i]);
        r0[(idx::ETA, 0)] = 0.0;
        let dz0 = self.mean.solve(&r0);
        step.mean = std::array::from_fn(|i| dz0[(i, 0)]);
        self.operators.solve(r, step);
        let mut correction = step.mean;
        for (c, row) in correction.iter_mut().zip(step.re.chunks_exact(stride)) {
            for v in &row[..nh] {
                *c += 2.0 * v;
            }
        }
        correction
    }

    /// The trial motion of the harmonics `z`: samples z + i·z'/ω, whose harmonics are
    /// Z_k·(1 − k) for signed k (Z_(−k) = conj Z_k).
    #[inline(always)]
    fn synthesize(&self, z: &Spectrum, motion: &mut Signals<LANES>) {
        let (s, nh, stride) = (self.s, self.harmonics, self.stride);
        // every bin is written below but the Nyquist one and the mean's imaginary part, which
        // are zero (the lanes past N_STATE stay zero through every transform)
        (motion.re[s / 2], motion.im[s / 2], motion.im[0]) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        motion.re[0][..N_STATE].copy_from_slice(&z.mean);
        for i in 0..N_STATE {
            let (z_re, z_im) = (&z.re[i * stride..][..nh], &z.im[i * stride..][..nh]);
            for (k0, (&re, &im)) in z_re.iter().zip(z_im).enumerate() {
                let kf = (k0 + 1) as f64;
                motion.re[k0 + 1][i] = re * (1.0 - kf);
                motion.im[k0 + 1][i] = im * (1.0 - kf);
                motion.re[s - k0 - 1][i] = re * (1.0 + kf);
                motion.im[s - k0 - 1][i] = -im * (1.0 + kf);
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
    #[cfg(target_arch = "x86_64")]
    if SimdWidth::detect_hardware() != SimdWidth::Scalar {
        // SAFETY: the CPU has avx2 and fma (what `detect_hardware` requires of any lanes), the
        // features `start_avx2` enables and `F64x<4>` needs.
        return unsafe { start_avx2(d, period, y0, a) };
    }
    start::<F64x<1>>(d, period, y0, a)
}

/// [`start`] compiled for AVX2 and FMA, the right-hand side sampled 4 times at once: the
/// lanes compute what the one-lane form computes (every `mul_add` is one rounding on every
/// path, and nothing else is fused), so the start is the same to the bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn start_avx2(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    a: &Mat<f64>,
) -> Option<State<f64>> {
    start::<F64x<4>>(d, period, y0, a)
}

/// The iteration of [`harmonic_start`], the right-hand side on `V`.
#[inline(always)]
fn start<V: Lanes>(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    a: &Mat<f64>,
) -> Option<State<f64>> {
    use idx::*;
    let balance = Balance::<V>::new(d, period, y0, a);
    let mut work = Workspace::take(balance.s, balance.stride);
    let orbit = iterate(&balance, &mut work);
    let start = orbit.map(|z0| {
        let mut start: State<f64> = std::array::from_fn(|i| y0[i] + z0[i]);
        // η + θ1 exactly as at the initial condition
        start[ETA] = y0[ETA] + y0[THETA1] - start[THETA1];
        start
    });
    WORKSPACE.with(|w| *w.borrow_mut() = Some(work));
    start.filter(|start| start.iter().all(|v| v.is_finite()))
}

/// The buffers of one point's iteration, kept between the points a thread solves (fresh ones
/// cost about 0.03 ms a point in allocation and page faults).
struct Workspace {
    motion: Signals<LANES>,
    packed: Signals<PAIRS>,
    r: Spectrum,
    z: Spectrum,
    step: Spectrum,
}

thread_local! {
    static WORKSPACE: std::cell::RefCell<Option<Workspace>> = const { std::cell::RefCell::new(None) };
}

impl Workspace {
    /// The thread's kept buffers for `s` samples and harmonics in rows of `stride` (new ones
    /// if it has none of that size), with the trial motion and its harmonics zero.
    fn take(s: usize, stride: usize) -> Self {
        let kept = WORKSPACE.with(|w| w.borrow_mut().take());
        match kept.filter(|w| w.motion.re.len() == s && w.z.re.len() == N_STATE * stride) {
            Some(mut w) => {
                for (r, i) in w.motion.re.iter_mut().zip(w.motion.im.iter_mut()) {
                    (*r, *i) = ([0.0; LANES], [0.0; LANES]);
                }
                w.z.mean = [0.0; N_STATE];
                w.z.re.fill(0.0);
                w.z.im.fill(0.0);
                w
            }
            None => Self {
                motion: Signals::zeros(s),
                packed: Signals::zeros(s),
                r: Spectrum::zeros(stride),
                z: Spectrum::zeros(stride),
                step: Spectrum::zeros(stride),
            },
        }
    }
}

/// The iterations of [`harmonic_start`] in the buffers `work`: the deviation z(0) of the start
/// from the initial condition, or `None` (no start).
#[inline(always)]
fn iterate<V: Lanes>(balance: &Balance<V>, work: &mut Workspace) -> Option<State<f64>> {
    let Workspace {
        motion,
        packed,
        r,
        z,
        step,
    } = work;
    let mut last = f64::INFINITY;
    let mut closest = f64::INFINITY;
    for _ in 0..MAX_ITERATIONS {
        closest = balance.residual(motion, packed, r)?;
        let correction = balance.correct(r, step);
        let size = weighted_norm(&correction);
        if !size.is_finite() || size > MAX_RATIO * last {
            return None;
        }
        last = size;
        z.add(step);
        balance.synthesize(z, motion);
        if size <= CONVERGED {
            break;
        }
    }
    if closest < MIN_MARGIN {
        // the orbit all but separates the teeth: near there the true map may have an
        // attractor other than this orbit, which the steps would converge to all the same
        return None;
    }
    Some(std::array::from_fn(|i| motion.re[0][i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Jacobian of the driveline's structure (q' = v, η' = Ω − v₁ exactly) whose rate rows
    /// are pseudo-random, stiff and damped like the driveline's.
    fn structured_jacobian(seed: u64) -> Mat<f64> {
        let mut x = seed;
        let mut next = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        Mat::from_fn(N_STATE, N_STATE, |i, j| {
            if i < DOF {
                f64::from(u8::from(j == DOF + i))
            } else if i == idx::ETA {
                -f64::from(u8::from(j == DOF + idx::THETA1))
            } else if j < DOF {
                1e6 * next()
            } else if j < 2 * DOF {
                1e2 * next()
            } else {
                1e3 * next()
            }
        })
    }

    /// The reduced solve of every harmonic satisfies the full system (iσ_k − Ā)·Z_k = R_k.
    #[test]
    fn reduced_solve_satisfies_the_full_system() {
        for seed in 1..4 {
            let a = structured_jacobian(seed);
            let (omega, nh) = (157.0, 63);
            let ops = Harmonics::new(&a, omega, nh);
            let n = ops.stride;
            let mut r = Spectrum::zeros(n);
            let mut x = seed;
            for v in r.re.iter_mut().chain(r.im.iter_mut()) {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            }
            let mut z = Spectrum::zeros(n);
            ops.solve(&r, &mut z);
            for k in 0..nh {
                let sigma = (k + 1) as f64 * omega;
                for i in 0..N_STATE {
                    let (mut re, mut im) = (-sigma * z.im[i * n + k], sigma * z.re[i * n + k]);
                    let mut scale = re.abs() + im.abs();
                    for j in 0..N_STATE {
                        re -= a[(i, j)] * z.re[j * n + k];
                        im -= a[(i, j)] * z.im[j * n + k];
                        scale += (a[(i, j)] * z.re[j * n + k]).abs();
                        scale += (a[(i, j)] * z.im[j * n + k]).abs();
                    }
                    let (er, ei) = (re - r.re[i * n + k], im - r.im[i * n + k]);
                    assert!(
                        er.abs().max(ei.abs()) <= 1e-9 * scale.max(1.0),
                        "seed {seed}, harmonic {}, row {i}: residual ({er:e}, {ei:e}) of {scale:e}",
                        k + 1
                    );
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn factors_avx2(a: &Mat<f64>) -> Harmonics {
        Harmonics::new(a, 157.0, 63)
    }

    /// The factors built inside an AVX2 function are those of the baseline build, bit for
    /// bit. (Row swaps written as blends, `(*a, *b) = if swap { (y, x) } else { (x, y) }`
    /// over whole rows, came out wrong there: rustc 1.95 vectorised them into a masked store
    /// of y into a followed by a reload of a for b, so both rows held y.)
    #[test]
    fn avx2_factors_equal_the_baseline_build() {
        #[cfg(target_arch = "x86_64")]
        if SimdWidth::detect_hardware() != SimdWidth::Scalar {
            for seed in 1..4 {
                let a = structured_jacobian(seed);
                let plain = Harmonics::new(&a, 157.0, 63);
                // SAFETY: the CPU has avx2 and fma.
                let fast = unsafe { factors_avx2(&a) };
                assert!(
                    plain.order
                        != (0..DOF * plain.stride)
                            .map(|x| (x / plain.stride) as u8)
                            .collect::<Vec<_>>(),
                    "no row was swapped"
                );
                assert_eq!(plain.order, fast.order);
                for (x, y) in plain
                    .lu_re
                    .iter()
                    .chain(&plain.lu_im)
                    .zip(fast.lu_re.iter().chain(&fast.lu_im))
                {
                    assert_eq!(x.to_bits(), y.to_bits());
                }
            }
        }
    }
}
