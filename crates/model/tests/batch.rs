//! The batch path against the scalar reference, and its determinism.

use drivesweep_model::batch::{simulate_batch, simulate_validated, validate_batch, BatchOptions};
use drivesweep_model::integrate::run_scalar;
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{simulate, Derived, Params, Simulation, Status};

/// Writes a line straight to this process's stderr, past libtest's output capture, so that
/// `cargo test` shows it for a passing test too (which SIMD widths really ran).
fn announce(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

/// SplitMix64: a small, well-known generator, so the random sets are the same on every run.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// The fixed mode of [`random_sets`]: 0.02 s of settling, a 0.02 s window.
fn fixed() -> Simulation {
    Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.02,
        window_s: 0.02,
        ..Simulation::default()
    }
}

/// Parameter sets drawn across Table 5's ranges, the damping ratios and 500–4000 rpm (solved
/// in the fixed mode, [`fixed`]).
fn random_sets(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| Params {
            flywheel_inertia_kgm2: rng.uniform(0.1, 0.3),
            support_span_mm: rng.uniform(40.0, 120.0),
            axis_offset_mm: rng.uniform(20.0, 60.0),
            backlash_mm: rng.uniform(0.1, 0.2),
            shaft_damping_ratio: rng.uniform(0.005, 0.075),
            mesh_damping_ratio: rng.uniform(0.03, 0.17),
            speed_rpm: rng.uniform(500.0, 4000.0),
            ..Params::default()
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn batch_equals_scalar_reference_on_random_sets() {
    let sets = random_sets(1000, 20221012);
    let sim = fixed();
    let batch = simulate_batch(&sets, &sim, &BatchOptions::default()).unwrap();
    let mut worst = (0.0, 0, 0);
    for (i, (p, b)) in sets.iter().zip(&batch).enumerate() {
        let s = simulate(p, &sim).unwrap();
        assert_eq!(s.status, b.status, "set {i}");
        let (s, b) = (
            s.measures.unwrap().to_array(),
            b.measures.unwrap().to_array(),
        );
        for k in 0..s.len() {
            let r = rel(s[k], b[k]);
            if r > worst.0 {
                worst = (r, i, k);
            }
        }
    }
    eprintln!(
        "SIMD {}: worst relative difference {:e} (set {}, measure {})",
        SimdWidth::detect().name(),
        worst.0,
        worst.1,
        worst.2
    );
    assert!(worst.0 < 1e-9, "{worst:?}");
}

#[test]
fn every_simd_width_agrees_with_the_scalar_reference() {
    let sets = random_sets(24, 7);
    let sim = fixed();
    let reference: Vec<_> = sets.iter().map(|p| simulate(p, &sim).unwrap()).collect();
    let widths = SimdWidth::all_here();
    announce(&format!(
        "batch = scalar reference: {}",
        SimdWidth::report(&widths)
    ));
    assert!(widths.contains(&SimdWidth::Avx2x8) || !SimdWidth::Avx2.runs_here());
    for simd in widths {
        let options = BatchOptions {
            chunk_sets: 16,
            simd: Some(simd),
            ..BatchOptions::default()
        };
        let out = simulate_batch(&sets, &sim, &options).unwrap();
        for (r, o) in reference.iter().zip(&out) {
            let (a, b) = (
                r.measures.unwrap().to_array(),
                o.measures.unwrap().to_array(),
            );
            for k in 0..a.len() {
                assert!(
                    rel(a[k], b[k]) < 1e-9,
                    "{simd:?} measure {k}: {} vs {}",
                    a[k],
                    b[k]
                );
            }
        }
    }
}

#[test]
fn results_are_bitwise_identical_whatever_threads_chunks_and_width() {
    // 37 sets: not a multiple of any lane width, so padding is exercised too.
    let sets = random_sets(37, 99);
    let sim = fixed();
    let run = |threads: usize, chunk_sets: usize, simd: SimdWidth| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            simulate_batch(
                &sets,
                &sim,
                &BatchOptions {
                    chunk_sets,
                    simd: Some(simd),
                    ..BatchOptions::default()
                },
            )
            .unwrap()
        })
    };
    let bits = |out: Vec<drivesweep_model::batch::SetOutcome>| -> Vec<u64> {
        out.iter()
            .flat_map(|o| o.measures.unwrap().to_array().map(f64::to_bits))
            .collect()
    };
    let reference = bits(run(1, 1, SimdWidth::Scalar));
    let widths = SimdWidth::all_here();
    announce(&format!(
        "fixed-mode batch bitwise: {}",
        SimdWidth::report(&widths)
    ));
    for (threads, chunk) in [(1, 8), (2, 8), (2, 1), (3, 64), (2, 5)] {
        for &simd in &widths {
            assert_eq!(
                bits(run(threads, chunk, simd)),
                reference,
                "{threads} threads, chunk {chunk}, {simd:?}"
            );
        }
    }
    // and the order of sets in a batch does not matter
    let mut reversed = sets.clone();
    reversed.reverse();
    let out = simulate_batch(&reversed, &sim, &BatchOptions::default()).unwrap();
    let mut back = bits(out);
    let chunks: Vec<Vec<u64>> = back.chunks(12).map(|c| c.to_vec()).rev().collect();
    back = chunks.concat();
    assert_eq!(back, reference);
}

#[test]
fn a_diverged_set_is_reported_and_the_batch_goes_on() {
    // Validation refuses every set that could diverge (a light support beyond the step's
    // stability, a 1e300 N·m excitation beyond fluct_torque_nm's range), so build divergence
    // from a huge excitation past validation, as `simulate_validated` allows.
    let mut sets = random_sets(9, 5);
    let sim = fixed();
    let setting = validate_batch(&sets, &sim).unwrap();
    sets[4].fluct_torque_nm = 1e300;
    assert!(sets[4].validate(&sim).is_err());
    let out = simulate_validated(&sets, &setting, &BatchOptions::default());
    assert_eq!(out[4].status, Status::Diverged);
    assert!(out[4].measures.is_none());
    for (i, o) in out.iter().enumerate() {
        if i != 4 {
            let alone = simulate(&sets[i], &sim).unwrap();
            assert_eq!(o.status, Status::Transient);
            let (a, b) = (
                alone.measures.unwrap().to_array(),
                o.measures.unwrap().to_array(),
            );
            for k in 0..a.len() {
                assert!(rel(a[k], b[k]) < 1e-9);
            }
        }
    }
    let d = Derived::new(&sets[4]);
    assert_eq!(run_scalar(&d, &sim, |_| {}).status, Status::Diverged);
}

/// The periodic mode of [`periodic_sets`]: a short search (a tolerance of 1e-7 within 4
/// periods) and `window_periods` periods in the window.
fn periodic(window_periods: f64) -> Simulation {
    Simulation {
        steady_tol: 1e-7,
        max_settle_periods: 4.0,
        window_periods,
        ..Simulation::default()
    }
}

/// [`periodic`] with the search starting at the initial condition (`harmonic_start` 0), or at
/// the harmonic-balance orbit (1) with a search of at most 2 periods: either way some points
/// settle and some do not, after different numbers of periods.
fn periodic_started(window_periods: f64, harmonic_start: f64) -> Simulation {
    Simulation {
        harmonic_start,
        max_settle_periods: if harmonic_start == 0.0 { 4.0 } else { 2.0 },
        ..periodic(window_periods)
    }
}

/// Sets for the periodic mode: random speeds (so different periods and steps in one group),
/// damping across its range, and (with [`periodic`]) a short search so that points stop after
/// different numbers of periods, some settled and some not, and lanes are refilled at
/// different steps.
fn periodic_sets(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| Params {
            flywheel_inertia_kgm2: rng.uniform(0.1, 0.3),
            backlash_mm: rng.uniform(0.1, 0.2),
            shaft_damping_ratio: rng.uniform(0.005, 0.075),
            mesh_damping_ratio: rng.uniform(0.03, 0.17),
            speed_rpm: rng.uniform(1200.0, 2500.0),
            ..Params::default()
        })
        .collect()
}

/// Every bit of an outcome that goes into a dataset.
fn outcome_bits(o: &drivesweep_model::batch::SetOutcome) -> Vec<u64> {
    let mut v: Vec<u64> = o
        .measures
        .map_or([f64::NAN; 12], |m| m.to_array())
        .iter()
        .map(|x| x.to_bits())
        .collect();
    v.extend([
        o.info.steady_error.unwrap_or(f64::NAN).to_bits(),
        u64::from(o.info.settle_periods.unwrap_or(u32::MAX)),
        o.info.dt_used_s.to_bits(),
        o.info.set_steps,
        o.status as u64,
    ]);
    v
}

#[test]
fn periodic_batch_is_bitwise_the_scalar_run_whatever_threads_chunks_width_and_order() {
    for (window_periods, harmonic_start) in [(1.0, 0.0), (2.0, 0.0), (1.0, 1.0), (2.0, 1.0)] {
        // 29 sets: not a multiple of any lane width
        let sets = periodic_sets(29, 11 + window_periods as u64);
        let sim = periodic_started(window_periods, harmonic_start);
        // The scalar reference computes sin/cos with the platform's libm, the lanes with the
        // engine's own kernels (equal to 1e-9; see `lanes`): the batch agrees with it to that,
        // and bitwise with itself at every width, thread count, chunk size and order.
        let one_lane = simulate_batch(
            &sets,
            &sim,
            &BatchOptions {
                chunk_sets: 1,
                simd: Some(SimdWidth::Scalar),
                ..BatchOptions::default()
            },
        )
        .unwrap();
        for (p, b) in sets.iter().zip(&one_lane) {
            let s = simulate(p, &sim).unwrap();
            assert_eq!(
                (
                    s.status,
                    s.info.settle_periods,
                    s.info.set_steps,
                    s.info.dt_used_s
                ),
                (
                    b.status,
                    b.info.settle_periods,
                    b.info.set_steps,
                    b.info.dt_used_s
                )
            );
            let (es, eb) = (s.info.steady_error.unwrap(), b.info.steady_error.unwrap());
            assert!(
                es == eb || (es - eb).abs() < 1e-6 * es.abs().max(1e-3),
                "{es} vs {eb}"
            );
            let (s, b) = (
                s.measures.unwrap().to_array(),
                b.measures.unwrap().to_array(),
            );
            for k in 0..12 {
                assert!(rel(s[k], b[k]) < 1e-9, "measure {k}: {} vs {}", s[k], b[k]);
            }
        }
        let scalar: Vec<Vec<u64>> = one_lane.iter().map(outcome_bits).collect();
        let statuses: Vec<Status> = one_lane.iter().map(|o| o.status).collect();
        let periods: Vec<_> = one_lane
            .iter()
            .map(|o| (o.info.settle_periods, o.info.steady_error))
            .collect();
        assert!(
            statuses.contains(&Status::Ok) && statuses.contains(&Status::NotSettled),
            "harmonic_start {harmonic_start}: {statuses:?} {periods:?}"
        );
        let widths = SimdWidth::all_here();
        announce(&format!(
            "periodic batch bitwise: {}",
            SimdWidth::report(&widths)
        ));
        for (threads, chunk) in [(1, 1), (2, 8), (3, 64), (2, 5)] {
            for &simd in &widths {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let out = pool.install(|| {
                    simulate_batch(
                        &sets,
                        &sim,
                        &BatchOptions {
                            chunk_sets: chunk,
                            simd: Some(simd),
                            ..BatchOptions::default()
                        },
                    )
                    .unwrap()
                });
                let bits: Vec<Vec<u64>> = out.iter().map(outcome_bits).collect();
                assert_eq!(
                    bits, scalar,
                    "{threads} threads, chunk {chunk}, {simd:?}, {window_periods} window periods, \
                     harmonic_start {harmonic_start}"
                );
            }
        }
        let mut reversed = sets.clone();
        reversed.reverse();
        let out = simulate_batch(&reversed, &sim, &BatchOptions::default()).unwrap();
        let mut bits: Vec<Vec<u64>> = out.iter().map(outcome_bits).collect();
        bits.reverse();
        assert_eq!(bits, scalar, "reversed order");
    }
}

#[test]
fn a_lane_is_refilled_as_soon_as_its_point_is_done() {
    // One slow point (low damping, near a torsional resonance) among quick ones: the group's
    // cost is the sum of what each point needs, which the per-point counts report, and every
    // count is a whole number of that point's periods.
    let mut sets = periodic_sets(16, 3);
    let sim = Simulation {
        max_settle_periods: 40.0,
        steady_tol: 1e-6,
        ..periodic(1.0)
    };
    sets[2].shaft_damping_ratio = 0.005;
    let out = simulate_batch(&sets, &sim, &BatchOptions::default()).unwrap();
    for (p, o) in sets.iter().zip(&out) {
        let period = drivesweep_model::Period::of(p, sim.dt_s).unwrap();
        assert_eq!(o.status, Status::Ok, "{p:?} {o:?}");
        assert_eq!(o.info.dt_used_s, period.dt_s);
        let periods = o.info.settle_periods.unwrap() as u64 + 1;
        assert_eq!(o.info.set_steps, periods * period.steps);
        assert!(o.info.steady_error.unwrap() <= 1e-6);
    }
}

#[test]
fn a_diverging_point_in_a_periodic_batch_is_reported_and_its_lane_reused() {
    let mut sets = periodic_sets(12, 5);
    let sim = periodic(1.0);
    let setting = validate_batch(&sets, &sim).unwrap();
    sets[3].fluct_torque_nm = 1e300; // beyond its range: past validation on purpose
    let out = simulate_validated(&sets, &setting, &BatchOptions::default());
    assert_eq!(out[3].status, Status::Diverged);
    assert!(out[3].measures.is_none());
    for (i, o) in out.iter().enumerate() {
        if i != 3 {
            let alone = simulate(&sets[i], &sim).unwrap();
            assert_eq!(
                (o.status, o.info.settle_periods, o.info.set_steps),
                (
                    alone.status,
                    alone.info.settle_periods,
                    alone.info.set_steps
                ),
                "set {i}"
            );
            let (a, b) = (
                alone.measures.unwrap().to_array(),
                o.measures.unwrap().to_array(),
            );
            for k in 0..12 {
                assert!(rel(a[k], b[k]) < 1e-9, "set {i} measure {k}");
            }
        }
    }
}
