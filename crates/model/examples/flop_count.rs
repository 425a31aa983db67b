//! Counts the floating-point operations of the batch path as written: one right-hand side (and
//! a step's base and one later stage), one RK4 step with its measure and order accumulation
//! and its divergence test, by running the generic code over a number type that counts every
//! operation it is asked to do (the same generic kernels the SIMD lanes use;
//! `drivesweep_model::bench_support::Counted`, whose count `sweep bench` reports as its flops
//! per set-step).
//!
//!     cargo run --release --example flop_count
//!
//! Flops: +, −, ×, ÷ and √ count one each, a fused multiply–add (`Real::mul_add`) two. Lane
//! operations that are not arithmetic (compare, select, abs, negate, min, max, finiteness
//! tests) are counted separately.

use drivesweep_model::bench_support::{count, set_step_flops, Counted};
use drivesweep_model::lanes::{atan_kernel, sin_cos_kernel};

fn main() {
    let f = set_step_flops();
    println!("one right-hand side on its own: {}", f.rhs);
    println!("  the base of a step (5 sin_cos at its start): {}", f.base);
    println!(
        "  one later stage, its angles turned from the base: {}",
        f.stage
    );
    println!("one RK4 step (4 right-hand sides): {}", f.rk4_step);
    println!("measures per step: {}", f.measures);
    println!("orders (the default 6) per step: {}", f.orders);
    println!("divergence check per step: {}", f.divergence_test);
    let (_, sin_cos) = count(|| sin_cos_kernel(Counted(123.4)));
    println!("  of which one sin_cos: {sin_cos}");
    let (_, atan) = count(|| atan_kernel(Counted(0.3)));
    println!("  of which one atan: {atan}");
    let step = f.rk4_step.flops();
    let stages = f.rhs.flops() + 3 * f.stage.flops();
    println!(
        "per set-step: {} flops ({} in the 4 right-hand sides, {} in the RK4 combination, {} in the measures, {} in the orders, {} in the divergence check)",
        f.total().flops(),
        stages,
        step - stages,
        f.measures.flops(),
        f.orders.flops(),
        f.divergence_test.flops()
    );
}
