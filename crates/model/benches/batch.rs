//! Criterion benchmarks of the batch path against the scalar reference.
//!
//! - `rhs/*`: the right-hand side alone, [`BENCH_SETS`] sets × [`RHS_EVALS`] evaluations per
//!   iteration, throughput in set-evaluations: `reference_f64` is `rhs::<f64>` (the scalar
//!   reference), `scalar`, `avx2`, `avx2x8`, `avx512` the batch path's lane vectors of 1, 4,
//!   8 (two AVX2 halves) and 8 lanes (through `bench_support::rhs_lane_evals`; the widths this
//!   CPU runs).
//! - `simulate/*`: a whole simulation (integration and measures) of 1, 64, 1,024 and 16,384
//!   sets on 1 and 2 rayon threads, at the width `SimdWidth::detect()` picks (lower it with
//!   `DRIVESWEEP_SIMD=avx2|avx2x8|scalar`), [`SIM_STEPS`] RK4 steps per set, all in the measurement
//!   window; throughput in set-steps. `scalar_reference/1` is `run_scalar` on one set.
//!
//! - `peak/fma_<simd>`: the machine's FMA peak on one thread, [`PEAK_ITERS`] steps of
//!   `bench_support::fma_peak`'s 12 independent fused multiply–add chains per iteration at
//!   each width this CPU runs (`fma_scalar`, `fma_avx2`, `fma_avx2x8`, `fma_avx512`);
//!   throughput in flops (an FMA is 2 per lane), the ceiling the `rhs/*` and `simulate/*`
//!   figures are read against (`sweep bench` measures it on every thread).
//!
//! - `steady/*`: the periodic steady state, search and window: one default point on the
//!   scalar path, 64 points across the main job's damping corners on the batch path (2
//!   threads); throughput in points.
//!
//! Run: `cargo bench -p drivesweep-model --bench batch` (a filter after `--` picks a subset,
//! e.g. `-- rhs/`). `cargo test` runs it in criterion's test mode: every benchmark once.

use std::hint::black_box;
use std::time::Duration;

use criterion::{
    criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use drivesweep_model::batch::{simulate_validated, validate_batch, BatchOptions, Setting};
use drivesweep_model::bench_support::{fma_peak, rhs_lane_evals, EVAL_DT_S};
use drivesweep_model::integrate::run_scalar;
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{initial_state, rhs, Derived, Params, Simulation, N_STATE};

/// Distinct parameter sets the benchmark cycles through (a multiple of every lane width).
const BENCH_SETS: usize = 8;
/// Right-hand-side evaluations per set and iteration of the `rhs` benchmarks.
const RHS_EVALS: usize = 1_000;
/// RK4 steps per set of the `simulate` benchmarks: settle_s = 0, window_s = 200·dt_s.
const SIM_STEPS: u64 = 200;
/// Batch sizes of the `simulate` benchmarks.
const SIM_SIZES: [usize; 4] = [1, 64, 1_024, 16_384];
/// Rayon thread counts of the `simulate` benchmarks.
const SIM_THREADS: [usize; 2] = [1, 2];
/// Steps of the FMA chains per iteration of the `peak` benchmarks (25 Mflop at AVX-512, about
/// 0.3 ms there).
const PEAK_ITERS: u64 = 1 << 17;

/// The benchmark's sets: the paper's validation case at 1000–4500 rpm and 30–100 N·m.
fn bench_sets() -> Vec<Params> {
    (0..BENCH_SETS)
        .map(|i| {
            let mut p = Params::default();
            p.speed_rpm = 1000.0 + 500.0 * i as f64;
            p.torque_nm = 30.0 + 10.0 * i as f64;
            p
        })
        .collect()
}

/// The benchmark sets' simulation setting: [`SIM_STEPS`] steps of the default `dt_s`, every
/// one measured.
fn bench_sim() -> Simulation {
    let mut sim = Simulation::default();
    sim.periodic_steady_state = 0.0; // raw throughput: a fixed number of steps
    sim.settle_s = 0.0;
    sim.window_s = SIM_STEPS as f64 * sim.dt_s;
    sim
}

/// The widths this CPU can run, narrowest first.
fn widths() -> Vec<SimdWidth> {
    let widths = SimdWidth::all_here();
    eprintln!("rhs benchmarks: {}", SimdWidth::report(&widths));
    widths
}

fn rhs_evaluations(c: &mut Criterion) {
    let derived: Vec<Derived<f64>> = bench_sets().iter().map(Derived::new).collect();
    let mut group = c.benchmark_group("rhs");
    group.throughput(Throughput::Elements((BENCH_SETS * RHS_EVALS) as u64));
    group.bench_function("reference_f64", |b| {
        b.iter(|| {
            let mut checksum = 0.0;
            for d in &derived {
                let mut y = initial_state(d);
                let mut dy = [0.0; N_STATE];
                for n in 0..RHS_EVALS {
                    let t = n as f64 * EVAL_DT_S;
                    let y_opaque: &mut [f64; N_STATE] = black_box(&mut y);
                    checksum += rhs(d, t, y_opaque, &mut dy).mesh_force;
                    black_box(&mut dy);
                }
            }
            checksum
        })
    });
    for simd in widths() {
        group.bench_function(simd.name(), |b| {
            b.iter(|| rhs_lane_evals(&derived, RHS_EVALS, simd).expect("a width this CPU has"))
        });
    }
    group.finish();
}

/// The FMA peak of one thread at every width this CPU runs; throughput in flops.
fn fma_peaks(c: &mut Criterion) {
    let mut group = c.benchmark_group("peak");
    for simd in SimdWidth::all_here() {
        // flops of one chain step, from the kernel's own count
        let per_iter = fma_peak(1, simd).expect("a width this CPU has").flops;
        group.throughput(Throughput::Elements(per_iter * PEAK_ITERS));
        group.bench_function(format!("fma_{}", simd.name()), |b| {
            b.iter(|| fma_peak(black_box(PEAK_ITERS), simd).expect("a width this CPU has"))
        });
    }
    group.finish();
}

fn simulations(c: &mut Criterion) {
    let variants = bench_sets();
    let sim = bench_sim();
    let setting: Setting = validate_batch(&variants, &sim).expect("the benchmark sets are valid");
    assert_eq!(setting.settle_steps + setting.window_steps, SIM_STEPS);
    let simd = SimdWidth::detect();
    let options = BatchOptions {
        simd: Some(simd),
        ..BatchOptions::default()
    };
    let mut group = c.benchmark_group("simulate");
    group.sampling_mode(SamplingMode::Flat);

    let p = variants[0];
    let d = Derived::new(&p);
    group.throughput(Throughput::Elements(SIM_STEPS));
    group.bench_function(BenchmarkId::new("scalar_reference", 1), |b| {
        b.iter(|| run_scalar(&d, &sim, |_| {}))
    });

    for threads in SIM_THREADS {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool");
        for sets in SIM_SIZES {
            let batch: Vec<Params> = variants.iter().copied().cycle().take(sets).collect();
            group.throughput(Throughput::Elements(sets as u64 * SIM_STEPS));
            let id = BenchmarkId::new(format!("batch_{}_{threads}t", simd.name()), sets);
            group.bench_with_input(id, &batch, |b, batch| {
                b.iter(|| pool.install(|| simulate_validated(batch, &setting, &options)))
            });
        }
    }
    group.finish();
}

/// The periodic steady state: one default point on the scalar path, and 64 points across the
/// damping corners of the main job on the batch path (2 threads); throughput in points.
fn steady_states(c: &mut Criterion) {
    let mut group = c.benchmark_group("steady");
    group.sampling_mode(SamplingMode::Flat);
    let p = Params::default();
    let sim = Simulation::default();
    group.throughput(Throughput::Elements(1));
    group.bench_function(BenchmarkId::new("scalar_point", 1), |b| {
        b.iter(|| drivesweep_model::simulate(black_box(&p), black_box(&sim)).expect("valid"))
    });
    let points: Vec<Params> = (0..64)
        .map(|i| {
            let mut q = Params::default();
            q.shaft_damping_ratio = [0.005, 0.04, 0.075][i % 3];
            q.mesh_damping_ratio = [0.03, 0.1, 0.17][(i / 3) % 3];
            q.flywheel_inertia_kgm2 = 0.1 + 0.2 * (i % 5) as f64 / 4.0;
            q
        })
        .collect();
    let setting = validate_batch(&points, &sim).expect("the benchmark points are valid");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a rayon pool");
    let options = BatchOptions::default();
    group.throughput(Throughput::Elements(points.len() as u64));
    let id = BenchmarkId::new(
        format!("batch_{}_2t", SimdWidth::detect().name()),
        points.len(),
    );
    group.bench_with_input(id, &points, |b, points| {
        b.iter(|| pool.install(|| simulate_validated(points, &setting, &options)))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = rhs_evaluations, fma_peaks, simulations, steady_states
}
criterion_main!(benches);
