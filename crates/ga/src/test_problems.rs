//! Textbook problems with known optima, for tests, benches and examples. Each evaluates its
//! batch serially and cannot fail.

use std::convert::Infallible;

use crate::Problem;

/// Sphere: f(x) = Σ xᵢ², minimum 0 at the origin; `dimension` variables in
/// `[-bound, bound]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sphere {
    /// Number of design variables.
    pub dimension: usize,
    /// Half-width of every variable's interval.
    pub bound: f64,
}

impl Problem for Sphere {
    type Error = Infallible;

    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(-self.bound, self.bound); self.dimension]
    }

    fn n_objectives(&self) -> usize {
        1
    }

    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(candidates
            .iter()
            .map(|x| vec![x.iter().map(|v| v * v).sum()])
            .collect())
    }
}

/// Rastrigin: f(x) = 10 n + Σ (xᵢ² − 10 cos 2πxᵢ), global minimum 0 at the origin, a local
/// minimum near every integer point; `dimension` variables in `[-5.12, 5.12]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Rastrigin {
    /// Number of design variables.
    pub dimension: usize,
}

impl Problem for Rastrigin {
    type Error = Infallible;

    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(-5.12, 5.12); self.dimension]
    }

    fn n_objectives(&self) -> usize {
        1
    }

    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        let tau = std::f64::consts::TAU;
        Ok(candidates
            .iter()
            .map(|x| {
                let sum: f64 = x.iter().map(|v| v * v - 10.0 * (tau * v).cos()).sum();
                vec![10.0 * x.len() as f64 + sum]
            })
            .collect())
    }
}

/// ZDT1 (Zitzler, Deb & Thiele, *Evolutionary Computation* 8(2), 2000): two objectives,
/// `dimension` variables in `[0, 1]` (30 in the original). f₁ = x₁,
/// g = 1 + 9 Σᵢ₌₂ xᵢ / (n − 1), f₂ = g (1 − √(f₁/g)). The Pareto front is f₂ = 1 − √f₁
/// (g = 1), with hypervolume 2/3 with respect to (1, 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Zdt1 {
    /// Number of design variables (at least 2).
    pub dimension: usize,
}

impl Default for Zdt1 {
    fn default() -> Self {
        Self { dimension: 30 }
    }
}

impl Problem for Zdt1 {
    type Error = Infallible;

    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 1.0); self.dimension]
    }

    fn n_objectives(&self) -> usize {
        2
    }

    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(candidates
            .iter()
            .map(|x| {
                let f1 = x[0];
                let tail = (x.len() - 1).max(1) as f64;
                let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / tail;
                vec![f1, g * (1.0 - (f1 / g).sqrt())]
            })
            .collect())
    }
}
