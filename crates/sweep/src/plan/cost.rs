//! The cost of a design's slowest point, known before any point runs: in the periodic mode a
//! point takes settling periods and a window of periods of T_p = q·60/speed_rpm each, so its
//! RK4 steps grow as 1/speed_rpm (about 5·10⁷ steps at 1 rpm, dt_s = 10⁻⁵ s, where 1500 rpm
//! takes 3·10⁴). The slowest point is the lowest speed the design reaches at the largest
//! period multiple q of its `fluct_order` levels; its expected steps are checked against
//! [`MAX_POINT_STEPS`], as the number of points is against `limits.max_points`.

use drivesweep_model::{Params, Period, Simulation};

use super::{spread, Generator, Plan, CHECKED_POINTS, EXPECTED_SETTLE_PERIODS};

/// The most RK4 steps the slowest point of a periodic design may be expected to take
/// (10⁷), unless forced: at the set-step rates `sweep bench --threads 1` measures on the
/// development machine (AVX-512: 2.0·10⁶ set-steps/s on the scalar path, 1.1·10⁷ on the batch
/// path), 5 s of one core for such a point alone and 0.9 core-seconds in a full batch, so
/// 1000 of them are a quarter of an hour of one core. At dt_s = 10⁻⁵ s with a one-period
/// window and q = 1 it is reached at 4.8 rpm (the lowest speed of the paper's designs,
/// 500 rpm, takes 1 % of it; 1 rpm took 59 s a point before it was refused).
pub const MAX_POINT_STEPS: u64 = 10_000_000;

/// The expected cost of a design's slowest point (periodic mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCost {
    /// The slowest point's shaft speed, the lowest the design reaches \[rpm\].
    pub speed_rpm: f64,
    /// Its `fluct_order` (the level with the most shaft revolutions per period) \[-\].
    pub fluct_order: f64,
    /// Its period.
    pub period: Period,
    /// Periods it is expected to take: [`EXPECTED_SETTLE_PERIODS`] (at most
    /// `max_settle_periods`) of settling, then `window_periods`.
    pub periods: u64,
    /// Expected RK4 steps, periods × steps per period.
    pub steps: u64,
}

impl PointCost {
    /// The expected cost of one parameter set `p` under `sim` (periodic mode; `None` in the
    /// fixed mode or when `p` has no period): what a front end simulating one case (`sweep
    /// simulate`) can check or warn of before it runs.
    pub fn of(p: &Params, sim: &Simulation) -> Option<PointCost> {
        if !sim.periodic() {
            return None;
        }
        let period = Period::of(p, sim.dt_s).ok()?;
        let settle = EXPECTED_SETTLE_PERIODS.min(sim.max_settle_periods as u64);
        let periods = settle.saturating_add(sim.window_periods as u64);
        Some(PointCost {
            speed_rpm: p.speed_rpm,
            fluct_order: p.fluct_order,
            period,
            periods,
            steps: periods.saturating_mul(period.steps),
        })
    }

    /// The warning for one case (`sweep simulate`, Python's `simulate`) expected to take more
    /// than [`MAX_POINT_STEPS`] RK4 steps: it runs as asked (nothing to force), but the user
    /// hears of the wait before it; `None` within the limit.
    pub fn warning(&self) -> Option<String> {
        (self.steps > MAX_POINT_STEPS).then(|| {
            format!(
                "speed_rpm = {} rpm: this case is expected to take {:.2e} RK4 steps ({} periods \
                 of T_p = {} s, {} steps of dt_s = {:e} s each), more than the {MAX_POINT_STEPS} \
                 a sweep point may take without --force; it may take minutes",
                self.speed_rpm,
                self.steps as f64,
                self.periods,
                self.period.period_s,
                self.period.steps,
                self.period.dt_s
            )
        })
    }

    /// `Err` naming `speed_rpm`, the cost and [`MAX_POINT_STEPS`] when the slowest point is
    /// expected to take more steps than that and `force` is not set.
    pub fn check(&self, force: bool) -> Result<(), String> {
        if force || self.steps <= MAX_POINT_STEPS {
            return Ok(());
        }
        // steps grow as 1/speed: the lowest speed within the limit at this step
        let lowest = self.speed_rpm * self.steps as f64 / MAX_POINT_STEPS as f64;
        Err(format!(
            "speed_rpm: the slowest point (speed_rpm = {} rpm) is expected to take {:.2e} RK4 \
             steps ({} periods of T_p = {} s, {} steps of dt_s = {:e} s each), more than the \
             {MAX_POINT_STEPS} a point may take (allowed: speed_rpm ≥ {:.3} rpm at this dt_s); \
             raise the lowest speed_rpm or dt_s, or pass --force",
            self.speed_rpm,
            self.steps as f64,
            self.periods,
            self.period.period_s,
            self.period.steps,
            self.period.dt_s,
            lowest
        ))
    }
}

/// The slowest point of `plan` whose variables span `ranges` (periodic mode; `None` in the
/// fixed mode, whose steps are the same at every point, or when the slowest point has no
/// period, which the design's other checks report). Looks at the lowest speed and at most
/// [`CHECKED_POINTS`] `fluct_order` levels.
pub(super) fn slowest(plan: &Plan, ranges: &[(f64, f64)]) -> Option<PointCost> {
    if !plan.periodic() {
        return None;
    }
    let position = |name: &str| plan.variables.iter().position(|v| v.name() == name);
    let mut p = plan.base;
    if let Some(k) = position("speed_rpm") {
        let lo = ranges[k].0;
        if lo.is_finite() {
            p.speed_rpm = lo;
        }
    }
    let orders: Vec<f64> = match (position("fluct_order"), &plan.generator) {
        (Some(k), Generator::Factorial(levels)) => spread(levels[k].len(), CHECKED_POINTS)
            .map(|j| levels[k].get(j))
            .collect(),
        _ => vec![p.fluct_order],
    };
    orders
        .into_iter()
        .filter_map(|x| {
            p.fluct_order = x;
            PointCost::of(&p, &plan.simulation)
        })
        .max_by_key(|c| c.steps)
}

#[cfg(test)]
mod tests {
    use super::super::tests::plan;
    use super::MAX_POINT_STEPS;

    fn periodic(design: &str) -> String {
        format!("name: t\nsimulation: {{dt_s: 1.0e-5}}\ndesign:\n  full_factorial:\n{design}")
    }

    #[test]
    fn a_design_reaching_low_speeds_is_refused_unless_forced_naming_speed_rpm() {
        // Regression: the only bound was 2^53 steps a point, so `speed_rpm: 1` ran 59 s a
        // point and a factorial over 0.5–2.5 rpm minutes.
        let p = plan(&periodic(
            "    backlash_mm: {values: [0.1, 0.2]}\n    speed_rpm: {min: 0.5, max: 2.5, levels: 5}\n",
        ))
        .unwrap();
        let c = p.slowest.unwrap();
        // T_p = 60/0.5 = 120 s, 1.2e7 steps of 1e-5 s, 7 settling periods and 1 window
        assert_eq!(
            (c.speed_rpm, c.period.steps, c.periods),
            (0.5, 12_000_000, 8)
        );
        assert_eq!(c.steps, 96_000_000);
        for e in [p.check_limits(false), p.check_size(false)] {
            let e = e.unwrap_err();
            assert!(
                e.starts_with("speed_rpm: the slowest point (speed_rpm = 0.5 rpm)")
                    && e.contains("9.60e7 RK4 steps")
                    && e.contains(&format!("more than the {MAX_POINT_STEPS} a point"))
                    && e.contains("speed_rpm ≥ 4.800 rpm")
                    && e.contains("--force"),
                "{e}"
            );
        }
        assert!(p.check_limits(true).is_ok() && p.check_size(true).is_ok());
        // the paper's lowest speed costs a hundredth of the limit
        let p = plan(&periodic("    speed_rpm: {values: [500, 4000]}\n")).unwrap();
        assert_eq!(p.slowest.unwrap().steps, 96_000);
        assert!(p.check_limits(false).is_ok());
    }

    #[test]
    fn the_slowest_point_takes_the_lowest_speed_and_the_longest_period() {
        // fluct_order 1.25 needs q = 4 shaft revolutions a period, 2 only one
        let p = plan(&periodic(
            "    fluct_order: {values: [2, 1.25]}\n    speed_rpm: {values: [3, 1000]}\n",
        ))
        .unwrap();
        let c = p.slowest.unwrap();
        assert_eq!(
            (c.speed_rpm, c.fluct_order, c.period.revolutions),
            (3.0, 1.25, 4)
        );
        assert!(p
            .check_limits(false)
            .unwrap_err()
            .contains("speed_rpm = 3 rpm"));
        // one case, as `sweep simulate` would run it: 1 rpm is 4.8e7 steps
        let mut one = drivesweep_model::Case::default();
        one.params.speed_rpm = 1.0;
        let c = super::PointCost::of(&one.params, &one.simulation).unwrap();
        assert_eq!(c.steps, 8 * 6_000_000);
        assert!(c.check(false).unwrap_err().contains("speed_rpm = 1 rpm"));
        let w = c.warning().unwrap();
        assert!(
            w.starts_with("speed_rpm = 1 rpm: this case is expected to take 4.80e7"),
            "{w}"
        );
        one.params.speed_rpm = 1500.0;
        let c = super::PointCost::of(&one.params, &one.simulation).unwrap();
        assert_eq!(c.warning(), None);
        // the base speed when speed_rpm is not varied; a random design's lowest end
        let text = "name: t\nbase: {speed_rpm: 2}\nsimulation: {dt_s: 1.0e-5}\ndesign:\n  latin_hypercube:\n    \
                    samples: 10\n    variables:\n      backlash_mm: {min: 0.1, max: 0.2}\n";
        assert_eq!(plan(text).unwrap().slowest.unwrap().speed_rpm, 2.0);
        let text = "name: t\nsimulation: {dt_s: 1.0e-5}\ndesign:\n  latin_hypercube:\n    \
                    samples: 10\n    variables:\n      speed_rpm: {min: 4, max: 2000}\n";
        let p = plan(text).unwrap();
        assert_eq!(p.slowest.unwrap().speed_rpm, 4.0);
        assert!(p.check_limits(false).is_err());
        // the fixed mode costs (settle_s + window_s)/dt_s at every speed: no slowest point
        let text =
            "name: t\nsimulation: {dt_s: 1.0e-5, periodic_steady_state: false, settle_s: 0.01, \
                    window_s: 0.01}\ndesign:\n  full_factorial:\n    speed_rpm: {values: [1, 2]}\n";
        let p = plan(text).unwrap();
        assert!(p.slowest.is_none() && p.check_limits(false).is_ok());
    }
}
