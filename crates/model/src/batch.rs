//! The batch integrator: many parameter sets at once, in SIMD lanes, on all cores.
//!
//! Sets are split into chunks (one rayon task each); a chunk is integrated one lane group at a
//! time — W sets side by side, W = 8 with AVX-512, 4 with AVX2, 1 otherwise (or 8 as two
//! AVX2 halves, [`SimdWidth::Avx2x8`], when asked for) — with the state,
//! the derived constants and the measure accumulators stored struct-of-arrays: one lane vector
//! per quantity. The right-hand side, the RK4 step and the measures are the very functions the
//! scalar reference runs ([`rhs`](crate::rhs), [`rk4_step`](crate::rk4::rk4_step) in its two
//! parts, [`MeasureAccumulator`]), instantiated for the crate-private lane type `F64x`, and so
//! are the divergence test
//! ([`state_is_sound`]) and the status rule
//! ([`classify`]). A lane whose state stops being sound is reported [`Status::Diverged`]
//! (its state is cleared and never read again); its neighbours are untouched.
//!
//! Every lane computes exactly what it would compute alone, so results are bitwise the same
//! whatever the thread count, the chunk size or a set's position in its group.

use rayon::prelude::*;

use crate::driveline::{initial_state, pack_sets, Derived, Phases, State, N_STATE};
use crate::error::ModelError;
use crate::lanes::{F64x, Lanes, Pair, SimdWidth};
use crate::measures::{classify, MeasureAccumulator, Measures, Status};
use crate::orders::{OrderAccumulator, OrderAmplitudes, OrderList, Rotation, MAX_ORDERS};
use crate::params::{Params, Simulation};
use crate::real::Real;
use crate::rk4::{rk4_first_stage, rk4_later_stages, state_is_sound, Driveline, OdeSystem};
use crate::steady::{Next, Period, RunInfo, SteadyOptions, SteadySolver};

/// The outcome of one parameter set in a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetOutcome {
    /// `ok`, `not_settled`, `quasi_periodic`, `chaotic` (periodic mode), `transient` (fixed
    /// mode), `implausible`, or `diverged` when a state or a measure became non-finite: the
    /// rule of [`classify`], as on the scalar path.
    pub status: Status,
    /// The section-10 measures; `None` when diverged.
    pub measures: Option<Measures>,
    /// The order amplitudes of the window, for [`BatchOptions::orders`]; `None` when diverged.
    pub orders: Option<OrderAmplitudes>,
    /// Steady-state error, periods, step and cost of the point.
    pub info: RunInfo,
    /// Periodic mode: the state at the start of the final window (rigid rotation removed) —
    /// a point of the orbit for `ok` and `unstable`, the latest state of the motion
    /// otherwise — from which a neighbouring point can be continued
    /// ([`crate::continuation::continued_start`]); `None` in the fixed mode and when diverged.
    pub orbit: Option<State<f64>>,
}

/// How a batch is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchOptions {
    /// Parameter sets per rayon task (rounded up to a whole number of lane groups).
    pub chunk_sets: usize,
    /// SIMD width; `None` detects the best the CPU has (see [`SimdWidth::detect`]).
    pub simd: Option<SimdWidth>,
    /// The shaft orders whose amplitudes every point reports.
    pub orders: OrderList,
}

impl Default for BatchOptions {
    fn default() -> Self {
        Self {
            chunk_sets: 64,
            simd: None,
            orders: OrderList::default(),
        }
    }
}

/// The simulation setting of a batch as its kernels use it: the requested time step, and
/// either the periodic steady state's options or the fixed mode's step counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// Requested RK4 step dt_s \[s\] (the periodic mode uses the largest step not above it
    /// that divides each point's period).
    pub dt_s: f64,
    /// Fixed mode: steps before the measurement window (0 in the periodic mode).
    pub settle_steps: u64,
    /// Fixed mode: steps (samples) in the window (0 in the periodic mode).
    pub window_steps: u64,
    /// Periodic mode: how the steady state is sought; `None` for the fixed mode.
    pub periodic: Option<SteadyOptions>,
}

impl Setting {
    /// The kernels' form of a simulation setting.
    pub fn of(sim: &Simulation) -> Self {
        if sim.periodic() {
            Self {
                dt_s: sim.dt_s,
                settle_steps: 0,
                window_steps: 0,
                periodic: Some(SteadyOptions::of(sim)),
            }
        } else {
            Self {
                dt_s: sim.dt_s,
                settle_steps: sim.settle_steps(),
                window_steps: sim.window_steps(),
                periodic: None,
            }
        }
    }

    /// The setting in words, for an error message: `dt_s = 1e-5 s, periodic steady state
    /// with steady_tol = …` or `dt_s = … s, fixed mode with settle_s = … s, window_s = … s`.
    pub fn describe(&self) -> String {
        match self.periodic {
            Some(o) => format!(
                "dt_s = {:e} s, periodic steady state with steady_tol = {:e}, max_settle_periods = {}, window_periods = {}",
                self.dt_s, o.tol, o.max_settle_periods, o.window_periods
            ),
            None => format!(
                "dt_s = {:e} s, fixed mode with settle_s = {} s, window_s = {} s",
                self.dt_s,
                self.settle_steps as f64 * self.dt_s,
                self.window_steps as f64 * self.dt_s
            ),
        }
    }
}

/// Validates every set with the batch's simulation setting `sim`; the error names the first
/// bad set by index. Returns the kernels' form of the setting.
pub fn validate_batch(sets: &[Params], sim: &Simulation) -> Result<Setting, (usize, ModelError)> {
    // Validation (with its eigenvalue problem) in parallel; the first bad set by index wins.
    let checks: Vec<Result<(), ModelError>> = sets.par_iter().map(|p| p.validate(sim)).collect();
    for (i, (p, check)) in sets.iter().zip(checks).enumerate() {
        check.map_err(|e| (i, e))?;
        if p.runup_rate_rpm_per_s > 0.0 {
            return Err((
                i,
                ModelError::InvalidParameter {
                    name: "runup_rate_rpm_per_s".into(),
                    value: p.runup_rate_rpm_per_s,
                    allowed: "0 on the batch path: a run-up is one transient, run by \
                              `sweep simulate` on the scalar path"
                        .into(),
                },
            ));
        }
    }
    Ok(Setting::of(sim))
}

/// Simulates every set on the batch path, in parallel on the current rayon pool, after
/// validating each one (the error names the first invalid set by index).
/// Outcomes are in the order of `sets`.
pub fn simulate_batch(
    sets: &[Params],
    sim: &Simulation,
    options: &BatchOptions,
) -> Result<Vec<SetOutcome>, (usize, ModelError)> {
    let setting = validate_batch(sets, sim)?;
    Ok(simulate_validated(sets, &setting, options))
}

/// [`simulate_batch`] for sets the caller has already validated ([`Params::validate`]) with
/// the simulation setting `setting` stands for. An unvalidated set is not unsafe, but its
/// results mean nothing (it may well diverge).
pub fn simulate_validated(
    sets: &[Params],
    setting: &Setting,
    options: &BatchOptions,
) -> Vec<SetOutcome> {
    simulate_validated_from(sets, &[], setting, options)
}

/// [`simulate_validated`] with each point's search started from `starts[i]` where it is
/// given (periodic mode: a state with the rigid rotation removed, at t = 0, e.g. a
/// neighbour's orbit through [`crate::continuation::continued_start`]) instead of the initial
/// condition of docs/model.md §7; `starts` may be shorter than `sets` (the rest start
/// plainly), and is ignored in the fixed mode.
pub fn simulate_validated_from(
    sets: &[Params],
    starts: &[Option<State<f64>>],
    setting: &Setting,
    options: &BatchOptions,
) -> Vec<SetOutcome> {
    let mut starts = starts.to_vec();
    starts.resize(sets.len(), None);
    let derived: Vec<Derived<f64>> = sets.par_iter().map(Derived::new).collect();
    let simd = options.simd.unwrap_or_else(SimdWidth::detect);
    let chunk = options.chunk_sets.max(1).div_ceil(simd.lanes()) * simd.lanes();
    let mut out = vec![
        SetOutcome {
            status: Status::Ok,
            measures: None,
            orders: None,
            info: RunInfo::fixed(setting.dt_s, 0),
            orbit: None,
        };
        sets.len()
    ];
    match setting.periodic {
        Some(steady) => {
            let periods: Vec<Period> = sets
                .par_iter()
                .map(|p| Period::of(p, setting.dt_s).expect("a validated set has a period"))
                .collect();
            out.par_chunks_mut(chunk)
                .zip(derived.par_chunks(chunk))
                .zip(periods.par_chunks(chunk))
                .zip(starts.par_chunks(chunk))
                .for_each(|(((out, d), periods), starts)| {
                    let chunk = PeriodicChunk {
                        sets: d,
                        periods,
                        starts,
                    };
                    simulate_periodic_chunk(&chunk, &steady, &options.orders, simd, out)
                });
        }
        None => out
            .par_chunks_mut(chunk)
            .zip(derived.par_chunks(chunk))
            .for_each(|(out, d)| simulate_chunk(d, setting, &options.orders, simd, out)),
    }
    out
}

/// Simulates one chunk of already-derived sets on the calling thread, lane group by lane group.
pub fn simulate_chunk(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    simd: SimdWidth,
    out: &mut [SetOutcome],
) {
    assert_eq!(sets.len(), out.len(), "one outcome per set");
    // A width the CPU lacks is lowered to the widest it has: the kernels below may only run
    // where their target features exist.
    let simd = simd.on(SimdWidth::detect_hardware());
    let w = simd.lanes();
    for (d, o) in sets.chunks(w).zip(out.chunks_mut(w)) {
        match simd {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx512 => {
                // SAFETY: `simd` was lowered to what `detect_hardware()` runs above, which is
                // `Avx512` only when the CPU reports avx512f, avx512dq, avx512vl, avx2 and fma.
                unsafe { group_avx512(d, setting, orders, o) }
            }
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx2x8 => {
                // SAFETY: `simd` was lowered to what `detect_hardware()` runs, and `Avx2x8`
                // runs only where the CPU reports avx2 and fma.
                unsafe { group_avx2x8(d, setting, orders, o) }
            }
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx2 => {
                // SAFETY: `simd` was lowered to what `detect_hardware()` runs, and `Avx2` runs
                // only where the CPU reports avx2 and fma.
                unsafe { group_avx2(d, setting, orders, o) }
            }
            #[cfg(target_arch = "x86_64")]
            _ if crate::real::has_fma() => {
                // SAFETY: the CPU has FMA, the one feature `group_scalar_fma` enables.
                unsafe { group_scalar_fma(d, setting, orders, o) }
            }
            _ => run_group::<F64x<1>>(d, setting, orders, o),
        }
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn group_avx512(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    run_group::<F64x<8>>(sets, setting, orders, out)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn group_avx2x8(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    run_group::<Pair<F64x<4>>>(sets, setting, orders, out)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn group_avx2(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    run_group::<F64x<4>>(sets, setting, orders, out)
}

/// The one-lane kernel compiled with FMA (each fused multiply–add one instruction; without
/// it, a call into the runtime's `fma`, the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn group_scalar_fma(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    run_group::<F64x<1>>(sets, setting, orders, out)
}

/// Packs up to `V::LANES` sets into one lane group: their derived constants and initial
/// states, lane `l` holding set `l`. A short group is padded with copies of its last set.
#[inline(always)]
pub(crate) fn pack_group<V: Lanes>(sets: &[Derived<f64>]) -> (Derived<V>, State<V>) {
    let d = pack_sets::<V>(sets);
    let y0: Vec<State<f64>> = (0..V::LANES)
        .map(|i| initial_state(&sets[i.min(sets.len() - 1)]))
        .collect();
    let y: State<V> = std::array::from_fn(|i| V::from_fn(|l| y0[l][i]));
    (d, y)
}

/// Writes the order rotation `r` of one set into lane `l` of `target`.
#[inline(always)]
fn write_rotation<V: Lanes>(target: &mut Rotation<V>, l: usize, r: &Rotation<f64>) {
    for j in 0..MAX_ORDERS {
        target.cos[j].set_lane(l, r.cos[j]);
        target.sin[j].set_lane(l, r.sin[j]);
    }
    target.n = r.n;
}

/// Integrates up to `V::LANES` sets side by side. A short group is padded with copies of its
/// last set, whose results are dropped.
#[inline(always)]
fn run_group<V: Lanes>(
    sets: &[Derived<f64>],
    setting: &Setting,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    debug_assert!(!sets.is_empty() && sets.len() <= V::LANES);
    let (d, mut y) = pack_group::<V>(sets);
    let mut rot = Rotation {
        cos: [V::splat(1.0); MAX_ORDERS],
        sin: [V::splat(0.0); MAX_ORDERS],
        n: orders.len(),
    };
    for l in 0..V::LANES {
        write_rotation(
            &mut rot,
            l,
            &orders.rotation(&sets[l.min(sets.len() - 1)], setting.dt_s),
        );
    }
    let (acc, oacc, alive) = integrate(&d, setting, &rot, &mut y);
    let info = RunInfo::fixed(setting.dt_s, setting.settle_steps + setting.window_steps);
    for (l, o) in out.iter_mut().enumerate() {
        *o = if V::mask_lane(alive, l) {
            let (status, measures) =
                classify(&sets[l], Status::Transient, acc.finish_with(|v| v.lane(l)));
            SetOutcome {
                status,
                orders: measures.map(|_| oacc.finish_with(orders.len(), |v| v.lane(l))),
                measures,
                info,
                orbit: None,
            }
        } else {
            SetOutcome {
                status: Status::Diverged,
                measures: None,
                orders: None,
                info,
                orbit: None,
            }
        };
    }
}

/// The time loop of a lane group: settle, then measure, freezing lanes that diverge.
/// Returns the accumulated measures and the mask of lanes still finite.
#[inline(always)]
fn integrate<T: Real>(
    d: &Derived<T>,
    setting: &Setting,
    rot: &Rotation<T>,
    y: &mut State<T>,
) -> (MeasureAccumulator<T>, OrderAccumulator<T>, T::Mask) {
    let dt = T::splat(setting.dt_s);
    let total = setting.settle_steps + setting.window_steps;
    let mut k1 = [T::splat(0.0); N_STATE];
    let mut acc = MeasureAccumulator::<T>::new();
    let mut oacc = OrderAccumulator::<T>::new();
    let mut alive = T::splat(0.0).is_finite();
    let sys = Driveline(d);
    let mut base = sys.base(T::splat(0.0), y);
    for n in 0..total {
        let t = T::splat(n as f64 * setting.dt_s);
        // the first stage samples the step's start, y(t) and f(t, y), before the later ones
        // move y on; the last sample needs f(t, y) only
        let aux = rk4_first_stage(&sys, t, y, &mut k1, &mut base);
        if n >= setting.settle_steps {
            acc.add(t, y, &k1, &aux, d.omega, d.half_backlash);
            oacc.add(rot, t, y, &k1, &aux, d.omega);
        }
        if n + 1 < total {
            rk4_later_stages(&sys, &base, t, dt, y, &k1);
        }
        // The divergence test of the scalar path, value by value.
        let finite = state_is_sound(d, y, &k1);
        if !T::mask_all(T::mask_and(alive, finite)) {
            alive = T::mask_and(alive, finite);
            clear_dead_lanes(alive, y);
        }
    }
    (acc, oacc, alive)
}

/// Sets the state of every lane outside `alive` to zero: a diverged lane's values are never
/// read again, and a finite state keeps its later steps on the fast path (a lane of
/// non-finite angles would send its group's sines and cosines to the kernel at every stage).
#[inline(always)]
fn clear_dead_lanes<T: Real>(alive: T::Mask, y: &mut State<T>) {
    for v in y.iter_mut() {
        *v = T::select(alive, *v, T::splat(0.0));
    }
}

/// One chunk of already-derived sets of the periodic mode: their periods and, where given,
/// the states their searches start from.
#[derive(Debug, Clone, Copy)]
pub struct PeriodicChunk<'a> {
    /// The sets' derived constants.
    pub sets: &'a [Derived<f64>],
    /// `periods[i]` is the period of `sets[i]`.
    pub periods: &'a [Period],
    /// `starts[i]`, where given, replaces the initial condition of `sets[i]` (docs/model.md
    /// §7); may be shorter than `sets`.
    pub starts: &'a [Option<State<f64>>],
}

/// Simulates one chunk of already-derived sets on the periodic steady state, on the calling
/// thread: one lane group works through the chunk as a queue. Every lane carries its own
/// point's step and period; a lane whose point is done (settled, out of periods, or diverged)
/// is refilled at once with the next point of the queue, so a chunk costs the sum of what its
/// points need.
pub fn simulate_periodic_chunk(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    simd: SimdWidth,
    out: &mut [SetOutcome],
) {
    let sets = chunk.sets;
    assert_eq!(sets.len(), out.len(), "one outcome per set");
    assert_eq!(sets.len(), chunk.periods.len(), "one period per set");
    assert!(
        chunk.starts.len() <= sets.len(),
        "at most one start per set"
    );
    if sets.is_empty() {
        return;
    }
    let simd = simd.on(SimdWidth::detect_hardware());
    match simd {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        SimdWidth::Avx512 => {
            // SAFETY: `simd` was lowered to what `detect_hardware()` runs above (see
            // `simulate_chunk`).
            unsafe { periodic_avx512(chunk, options, orders, out) }
        }
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        SimdWidth::Avx2x8 => {
            // SAFETY: as above.
            unsafe { periodic_avx2x8(chunk, options, orders, out) }
        }
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        SimdWidth::Avx2 => {
            // SAFETY: as above.
            unsafe { periodic_avx2(chunk, options, orders, out) }
        }
        #[cfg(target_arch = "x86_64")]
        _ if crate::real::has_fma() => {
            // SAFETY: the CPU has FMA, the one feature `periodic_scalar_fma` enables.
            unsafe { periodic_scalar_fma(chunk, options, orders, out) }
        }
        _ => periodic_queue::<F64x<1>>(chunk, options, orders, out),
    }
}

/// The one-lane periodic kernel compiled with FMA (as `group_scalar_fma`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn periodic_scalar_fma(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    periodic_queue::<F64x<1>>(chunk, options, orders, out)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn periodic_avx512(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    periodic_queue::<F64x<8>>(chunk, options, orders, out)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn periodic_avx2x8(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    periodic_queue::<Pair<F64x<4>>>(chunk, options, orders, out)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn periodic_avx2(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    periodic_queue::<F64x<4>>(chunk, options, orders, out)
}

/// What one lane of a periodic group is doing.
struct LaneWork {
    /// The point (index into the chunk), `None` once the queue is empty.
    point: Option<usize>,
    solver: Option<SteadySolver>,
    /// Steps per period of the point.
    steps: u64,
    /// Steps done in the current period.
    k: u64,
    /// Window periods still to integrate after the search (0 while searching).
    window_left: u32,
    /// RK4 steps the point has cost.
    cost: u64,
}

impl LaneWork {
    /// A lane with no point.
    #[inline(always)]
    fn idle() -> Self {
        LaneWork {
            point: None,
            solver: None,
            steps: u64::MAX,
            k: 0,
            window_left: 0,
            cost: 0,
        }
    }

    /// Where the lane's point goes after the period that ended in `end` with `measures`: the
    /// start of its next period, `true` when that period opens a fresh measuring window (a new
    /// search step), or `None` when the point is finished.
    #[inline(always)]
    fn next_start(
        &mut self,
        end: State<f64>,
        measures: &Measures,
        options: &SteadyOptions,
    ) -> Option<(State<f64>, bool)> {
        let solver = self.solver.as_mut().expect("a busy lane has a solver");
        if self.window_left > 0 {
            self.window_left -= 1;
            (self.window_left > 0).then_some((end, false))
        } else {
            match solver.after_period(&end, measures) {
                Next::Period(x) => Some((x, true)),
                Next::Extend => Some((end, false)),
                Next::Finish => {
                    // the window's further (window_periods − 1)·n periods
                    let more = (options.window_periods.max(1) - 1) * solver.window_len() as u32;
                    self.window_left = more;
                    (more > 0).then_some((end, false))
                }
            }
        }
    }
}

/// The lane vectors of a periodic group: each lane's constants, state, step, step count, order
/// rotation and accumulators.
struct Group<V: Lanes> {
    d: Derived<V>,
    y: State<V>,
    dt: V,
    /// Steps done in the current period, as a float (t = kf·dt).
    kf: V,
    rot: Rotation<V>,
    acc: MeasureAccumulator<V>,
    oacc: OrderAccumulator<V>,
    k1: State<V>,
    /// The current step's sines and cosines ([`Phases`]), refilled in place every step.
    base: Phases<V>,
}

impl<V: Lanes> Group<V> {
    /// Integrates every lane `run` steps, accumulating the measures and freezing a lane whose
    /// state stops being sound. Returns the mask of lanes that stayed sound.
    #[inline(always)]
    fn advance(&mut self, run: u64) -> V::Mask {
        let mut finite_all = V::splat(0.0).is_finite();
        let sys = Driveline(&self.d);
        for _ in 0..run {
            let t = self.kf * self.dt;
            // the step's start is sampled between its first stage and the later ones
            let aux = rk4_first_stage(&sys, t, &self.y, &mut self.k1, &mut self.base);
            self.acc.add(
                t,
                &self.y,
                &self.k1,
                &aux,
                self.d.omega,
                self.d.half_backlash,
            );
            self.oacc
                .add(&self.rot, t, &self.y, &self.k1, &aux, self.d.omega);
            rk4_later_stages(&sys, &self.base, t, self.dt, &mut self.y, &self.k1);
            self.kf += V::splat(1.0);
            let finite = state_is_sound(&self.d, &self.y, &self.k1);
            if !V::mask_all(finite) {
                // a diverged lane is reported below; its values are not read again
                finite_all = V::mask_and(finite_all, finite);
                clear_dead_lanes(finite_all, &mut self.y);
            }
        }
        finite_all
    }

    /// Writes the state `y0` into lane `l`.
    #[inline(always)]
    fn set_state_lane(&mut self, l: usize, y0: &State<f64>) {
        for (slot, &v) in self.y.iter_mut().zip(y0) {
            slot.set_lane(l, v);
        }
    }
}

/// The chunk a periodic group works through, and where its outcomes go.
struct Queue<'a> {
    sets: &'a [Derived<f64>],
    periods: &'a [Period],
    starts: &'a [Option<State<f64>>],
    options: &'a SteadyOptions,
    orders: &'a OrderList,
    out: &'a mut [SetOutcome],
    /// The next point to load.
    next_point: usize,
}

impl Queue<'_> {
    /// Loads the next point of the queue into lane `l` (or leaves it idle).
    #[inline(always)]
    fn load<V: Lanes>(&mut self, l: usize, lane: &mut LaneWork, g: &mut Group<V>) {
        if self.next_point >= self.sets.len() {
            lane.point = None;
            lane.solver = None;
            lane.steps = u64::MAX;
            return;
        }
        let (sets, periods) = (self.sets, self.periods);
        let i = self.next_point;
        self.next_point += 1;
        sets[i].write_lane(&mut g.d, |slot, v| slot.set_lane(l, v));
        let y0 = initial_state(&sets[i]);
        // a continued start, or the solver's own (the harmonic-balance orbit, or y0)
        let solver = match self.starts.get(i).copied().flatten() {
            Some(start) => {
                SteadySolver::continued(&sets[i], &periods[i], &y0, *self.options, &start)
            }
            None => SteadySolver::new(&sets[i], &periods[i], &y0, *self.options),
        };
        g.set_state_lane(l, &solver.window_start());
        g.dt.set_lane(l, periods[i].dt_s);
        write_rotation(
            &mut g.rot,
            l,
            &self.orders.rotation(&sets[i], periods[i].dt_s),
        );
        *lane = LaneWork {
            point: Some(i),
            solver: Some(solver),
            steps: periods[i].steps,
            k: 0,
            window_left: 0,
            cost: 0,
        };
    }

    /// Reports `lane`'s point `point` diverged, `lane.k` steps into its current period.
    #[inline(always)]
    fn diverged(&mut self, point: usize, lane: &mut LaneWork) {
        lane.cost += lane.k;
        let solver = lane.solver.as_ref().expect("a busy lane has a solver");
        self.out[point] = SetOutcome {
            status: Status::Diverged,
            measures: None,
            orders: None,
            info: solver.info(&self.periods[point], lane.cost),
            orbit: None,
        };
    }

    /// Ends the period lane `l`'s point `point` has just completed: either restarts the lane on
    /// the point's next period (clearing its lane of `refresh` when that period opens a fresh
    /// window) or reports the point. Returns whether the point is done.
    #[inline(always)]
    fn end_period<V: Lanes>(
        &mut self,
        l: usize,
        point: usize,
        lane: &mut LaneWork,
        g: &mut Group<V>,
        refresh: &mut V::Mask,
    ) -> bool {
        lane.cost += lane.steps;
        let mut end: State<f64> = std::array::from_fn(|i| g.y[i].lane(l));
        self.periods[point].unwind(&mut end);
        let measures = g.acc.finish_with(|v| v.lane(l));
        match lane.next_start(end, &measures, self.options) {
            Some((x, fresh_window)) => {
                g.set_state_lane(l, &x);
                if fresh_window {
                    V::mask_set_lane(refresh, l, false);
                }
                lane.k = 0;
                g.kf.set_lane(l, 0.0);
                false
            }
            None => {
                let solver = lane.solver.as_ref().expect("a busy lane has a solver");
                let (status, measures) = classify(&self.sets[point], solver.status(), measures);
                self.out[point] = SetOutcome {
                    status,
                    orders: measures.map(|_| g.oacc.finish_with(self.orders.len(), |v| v.lane(l))),
                    measures,
                    info: solver.info(&self.periods[point], lane.cost),
                    orbit: measures.map(|_| solver.window_start()),
                };
                true
            }
        }
    }
}

/// The lane-group work queue of [`simulate_periodic_chunk`].
#[inline(always)]
fn periodic_queue<V: Lanes>(
    chunk: &PeriodicChunk<'_>,
    options: &SteadyOptions,
    orders: &OrderList,
    out: &mut [SetOutcome],
) {
    let sets = chunk.sets;
    let (d, y) = pack_group::<V>(&sets[..sets.len().min(V::LANES)]);
    let base = Phases::of(&d, V::splat(0.0), &y);
    let mut g = Group {
        d,
        y,
        dt: V::splat(0.0),
        kf: V::splat(0.0),
        rot: Rotation {
            cos: [V::splat(1.0); MAX_ORDERS],
            sin: [V::splat(0.0); MAX_ORDERS],
            n: orders.len(),
        },
        acc: MeasureAccumulator::<V>::new(),
        oacc: OrderAccumulator::<V>::new(),
        k1: [V::splat(0.0); N_STATE],
        base,
    };
    let mut queue = Queue {
        sets,
        periods: chunk.periods,
        starts: chunk.starts,
        options,
        orders,
        out,
        next_point: 0,
    };
    let mut lanes: Vec<LaneWork> = (0..V::LANES).map(|_| LaneWork::idle()).collect();
    for (l, lane) in lanes.iter_mut().enumerate() {
        queue.load(l, lane, &mut g);
    }
    while lanes.iter().any(|l| l.point.is_some()) {
        // Steps until the next lane ends a period.
        let run = lanes
            .iter()
            .map(|l| l.steps - l.k)
            .min()
            .unwrap_or(1)
            .max(1);
        let finite_all = g.advance(run);
        for lane in lanes.iter_mut() {
            if lane.point.is_some() {
                lane.k += run;
            }
        }
        let mut refresh = V::mask_splat(true);
        for l in 0..V::LANES {
            let lane = &mut lanes[l];
            let Some(point) = lane.point else { continue };
            let diverged = !V::mask_lane(finite_all, l);
            if !diverged && lane.k < lane.steps {
                continue;
            }
            let done = if diverged {
                queue.diverged(point, lane);
                true
            } else {
                queue.end_period(l, point, lane, &mut g, &mut refresh)
            };
            if done {
                queue.load(l, lane, &mut g);
                V::mask_set_lane(&mut refresh, l, false);
                lane.k = 0;
                g.kf.set_lane(l, 0.0);
            }
        }
        g.acc.reset_lanes(refresh);
        g.oacc.reset_lanes(refresh);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short() -> Simulation {
        Simulation {
            periodic_steady_state: 0.0,
            settle_s: 0.02,
            window_s: 0.01,
            ..Simulation::default()
        }
    }

    #[test]
    fn a_diverging_lane_leaves_its_neighbours_untouched() {
        let good = Params::default();
        let sim = short();
        let mut sets = vec![good; 8];
        let alone = simulate_batch(&sets[..1], &sim, &BatchOptions::default()).unwrap()[0];
        // Lane 3 diverges: beyond the RK4 bound (validation is bypassed on purpose).
        let mut bad_d: Vec<Derived<f64>> = sets.iter().map(Derived::new).collect();
        let mut setting = Setting::of(&sim);
        let modes = crate::modes::modes(&good).unwrap();
        let unstable_dt = modes.stability_bound_s().0 * 1.2;
        // the whole group shares dt, so make lane 3 stiffer instead: a much stiffer mesh
        bad_d[3].km *= 1e4;
        setting.dt_s = sim.dt_s;
        assert!(unstable_dt > sim.dt_s);
        let widths = SimdWidth::all_here();
        crate::lanes::announce(&format!("a diverging lane: {}", SimdWidth::report(&widths)));
        for simd in widths {
            let mut out = vec![alone; 8];
            simulate_chunk(&bad_d, &setting, &OrderList::default(), simd, &mut out);
            assert_eq!(out[3].status, Status::Diverged, "{simd:?}");
            assert!(out[3].measures.is_none());
            for (i, o) in out.iter().enumerate() {
                if i != 3 {
                    assert_eq!(*o, alone, "lane {i} with {simd:?}");
                }
            }
        }
        sets.clear();
    }
}
