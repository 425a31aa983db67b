//! Counts the floating-point operations of the batch path as written: one right-hand side,
//! one RK4 step with its measure accumulation, by running the generic code over a number type
//! that counts every operation it is asked to do (the same generic kernels the SIMD lanes use).
//!
//!     cargo run --release --example flop_count
//!
//! Flops: +, −, ×, ÷ and √ count one each (no fused multiply–add is used). Lane operations
//! that are not arithmetic (compare, select, abs, negate, min, max) are counted separately.

use std::cell::Cell;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use drivesweep_model::driveline::{initial_state, Derived, N_STATE};
use drivesweep_model::lanes::{atan_kernel, sin_cos_kernel};
use drivesweep_model::measures::MeasureAccumulator;
use drivesweep_model::real::Real;
use drivesweep_model::rk4::{rk4_step, Driveline};
use drivesweep_model::{Params, Simulation};

thread_local! {
    static ARITH: Cell<[u64; 6]> = const { Cell::new([0; 6]) }; // + − × ÷ √ fma
    static OTHER: Cell<u64> = const { Cell::new(0) };
}

fn arith(k: usize) {
    ARITH.with(|c| {
        let mut a = c.get();
        a[k] += 1;
        c.set(a);
    });
}
fn other() {
    OTHER.with(|c| c.set(c.get() + 1));
}
fn snapshot() -> ([u64; 6], u64) {
    (ARITH.with(|c| c.get()), OTHER.with(|c| c.get()))
}

/// An f64 that counts what is done with it.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct Counted(f64);

macro_rules! op {
    ($tr:ident, $m:ident, $atr:ident, $am:ident, $op:tt, $k:expr) => {
        impl $tr for Counted {
            type Output = Counted;
            fn $m(self, o: Counted) -> Counted {
                arith($k);
                Counted(self.0 $op o.0)
            }
        }
        impl $atr for Counted {
            fn $am(&mut self, o: Counted) {
                *self = *self $op o;
            }
        }
    };
}
op!(Add, add, AddAssign, add_assign, +, 0);
op!(Sub, sub, SubAssign, sub_assign, -, 1);
op!(Mul, mul, MulAssign, mul_assign, *, 2);
impl Div for Counted {
    type Output = Counted;
    fn div(self, o: Counted) -> Counted {
        arith(3);
        Counted(self.0 / o.0)
    }
}
impl Neg for Counted {
    type Output = Counted;
    fn neg(self) -> Counted {
        other();
        Counted(-self.0)
    }
}

impl Real for Counted {
    type Mask = bool;
    fn splat(v: f64) -> Self {
        Counted(v)
    }
    fn sqrt(self) -> Self {
        arith(4);
        Counted(self.0.sqrt())
    }
    fn sin_cos(self) -> (Self, Self) {
        sin_cos_kernel(self)
    }
    fn atan(self) -> Self {
        atan_kernel(self)
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        arith(5);
        Counted(self.0.mul_add(a.0, b.0))
    }
    fn abs(self) -> Self {
        other();
        Counted(self.0.abs())
    }
    fn min(self, o: Self) -> Self {
        other();
        if o.0 < self.0 {
            o
        } else {
            self
        }
    }
    fn max(self, o: Self) -> Self {
        other();
        if o.0 > self.0 {
            o
        } else {
            self
        }
    }
    fn gt(self, o: Self) -> bool {
        other();
        self.0 > o.0
    }
    fn lt(self, o: Self) -> bool {
        other();
        self.0 < o.0
    }
    fn le(self, o: Self) -> bool {
        other();
        self.0 <= o.0
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        other();
        if m {
            a
        } else {
            b
        }
    }
    fn is_finite(self) -> bool {
        other();
        self.0.is_finite()
    }
    fn mask_and(a: bool, b: bool) -> bool {
        a && b
    }
    fn mask_all(m: bool) -> bool {
        m
    }
}

fn report(what: &str, before: ([u64; 6], u64), after: ([u64; 6], u64)) -> u64 {
    let d: Vec<u64> = (0..6).map(|k| after.0[k] - before.0[k]).collect();
    let flops: u64 = d[..5].iter().sum::<u64>() + 2 * d[5];
    println!(
        "{what}: {flops} flops (+ {}, − {}, × {}, ÷ {}, √ {}, fused × + {}), {} other lane operations, {} arithmetic instructions",
        d[0],
        d[1],
        d[2],
        d[3],
        d[4],
        d[5],
        after.1 - before.1,
        d.iter().sum::<u64>()
    );
    flops
}

fn main() {
    let p = Params::default();
    let d64 = Derived::new(&p);
    let d: Derived<Counted> = Derived::pack(&[d64], |v| Counted(v.next().expect("one set")));
    let y0 = initial_state(&d64);
    let mut y: [Counted; N_STATE] = std::array::from_fn(|i| Counted(y0[i]));
    let mut k1 = [Counted(0.0); N_STATE];
    let sys = Driveline(&d);

    let s0 = snapshot();
    let mut dy = [Counted(0.0); N_STATE];
    let _ = drivesweep_model::driveline::rhs(&d, Counted(0.0), &y, &mut dy);
    let s1 = snapshot();
    let rhs = report("one right-hand side", s0, s1);

    let s2 = snapshot();
    let y_n = y;
    let dt = Counted(Simulation::default().dt_s);
    let aux = rk4_step(&sys, Counted(0.0), dt, &mut y, &mut k1);
    let s3 = snapshot();
    let step = report("one RK4 step (4 right-hand sides)", s2, s3);

    let mut acc = MeasureAccumulator::<Counted>::new();
    let s4 = snapshot();
    acc.add(Counted(0.0), &y_n, &k1, &aux, d.omega, d.half_backlash);
    let mut sum = Counted(0.0);
    for i in 0..N_STATE {
        sum += y[i] + k1[i];
    }
    let _ = sum.is_finite();
    let s5 = snapshot();
    let meas = report("measures + divergence check per step", s4, s5);

    let s6 = snapshot();
    let _ = sin_cos_kernel(Counted(123.4));
    let s7 = snapshot();
    report("  of which one sin_cos", s6, s7);
    let _ = atan_kernel(Counted(0.3));
    let s8 = snapshot();
    report("  of which one atan", s7, s8);
    println!(
        "per set-step: {} flops ({} in the 4 right-hand sides, {} in the RK4 combination, {} in the measures)",
        step + meas,
        4 * rhs,
        step - 4 * rhs,
        meas
    );
}
