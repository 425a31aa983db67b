//! Computed order tracking of a transient (a run-up's time series), the way a test rig's
//! run-up is analysed: the signal resampled at uniform shaft angle, then one DFT per block of
//! whole revolutions, each block at its own mean speed.
//!
//! In the angle domain a shaft order k is a fixed number of cycles per revolution whatever the
//! speed, so a block of R revolutions holds k·R cycles of it and the bin k·R reads its
//! amplitude; a Hann window (amplitude corrected by its coherent gain 1/2) keeps the change of
//! amplitude along the block from leaking into the neighbouring orders.

/// Samples per shaft revolution after resampling (orders up to 64 resolved).
pub(crate) const SAMPLES_PER_REV: usize = 128;

/// Order spectra of a transient, block by block.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderTrack {
    /// Mean shaft speed of each block \[rpm\].
    pub rpm: Vec<f64>,
    /// Time at each block's middle \[s\].
    pub time_s: Vec<f64>,
    /// The orders of the spectra: m/R for m = 0 … (R·max order) \[-\].
    pub orders: Vec<f64>,
    /// `amplitude[b][m]`: amplitude of order `orders[m]` in block `b`, in the signal's unit.
    pub amplitude: Vec<Vec<f64>>,
}

impl OrderTrack {
    /// The amplitude of order `k` in every block (the nearest order of the spectra).
    pub fn cut(&self, k: f64) -> Vec<f64> {
        let m = self
            .orders
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - k).abs().total_cmp(&(b.1 - k).abs()))
            .map_or(0, |(m, _)| m);
        self.amplitude.iter().map(|a| a[m]).collect()
    }
}

/// Tracks the orders up to `max_order` of `signal`, sampled at times `t` \[s\] with the shaft
/// angle `angle` \[rad\] (increasing), in blocks of `revs` revolutions advanced by half a
/// block. `None` when the angle does not increase or spans less than one block.
pub fn track(
    t: &[f64],
    angle: &[f64],
    signal: &[f64],
    revs: usize,
    max_order: f64,
) -> Option<OrderTrack> {
    let n = t.len().min(angle.len()).min(signal.len());
    if n < 2 || revs == 0 || angle.windows(2).take(n - 1).any(|w| w[1] <= w[0]) {
        return None;
    }
    let tau = std::f64::consts::TAU;
    let step = tau / SAMPLES_PER_REV as f64;
    let span = angle[n - 1] - angle[0];
    let m_total = (span / step).floor() as usize;
    // resample signal and time at uniform angle, linearly between the samples
    let (mut s_a, mut t_a) = (Vec::with_capacity(m_total), Vec::with_capacity(m_total));
    let mut j = 0;
    for i in 0..m_total {
        let a = angle[0] + i as f64 * step;
        while j + 2 < n && angle[j + 1] < a {
            j += 1;
        }
        let u = ((a - angle[j]) / (angle[j + 1] - angle[j])).clamp(0.0, 1.0);
        s_a.push(signal[j] + u * (signal[j + 1] - signal[j]));
        t_a.push(t[j] + u * (t[j + 1] - t[j]));
    }
    let block = revs * SAMPLES_PER_REV;
    if s_a.len() < block {
        return None;
    }
    let bins = ((max_order * revs as f64).floor() as usize).min(block / 2);
    let orders: Vec<f64> = (0..=bins).map(|m| m as f64 / revs as f64).collect();
    let window: Vec<f64> = (0..block)
        .map(|i| 0.5 - 0.5 * (tau * i as f64 / block as f64).cos())
        .collect();
    let gain: f64 = window.iter().sum();
    let mut out = OrderTrack {
        rpm: Vec::new(),
        time_s: Vec::new(),
        orders,
        amplitude: Vec::new(),
    };
    let mut start = 0;
    while start + block <= s_a.len() {
        let seg = &s_a[start..start + block];
        let duration = t_a[start + block - 1] - t_a[start];
        out.rpm
            .push(60.0 * (block - 1) as f64 / SAMPLES_PER_REV as f64 / duration);
        out.time_s.push(0.5 * (t_a[start] + t_a[start + block - 1]));
        let spectrum: Vec<f64> = (0..=bins)
            .map(|m| {
                let (mut re, mut im) = (0.0, 0.0);
                let w = tau * m as f64 / block as f64;
                for (i, (v, h)) in seg.iter().zip(&window).enumerate() {
                    let (s, c) = (w * i as f64).sin_cos();
                    re += v * h * c;
                    im += v * h * s;
                }
                let scale = if m == 0 { 1.0 } else { 2.0 };
                scale * re.hypot(im) / gain
            })
            .collect();
        out.amplitude.push(spectrum);
        start += block / 2;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tone of order 2 and one of order 10 on a shaft whose speed rises linearly: every
    /// block reads both amplitudes (Hann-windowed, to 1e-3) at its own mean speed, and nothing
    /// at order 3.
    #[test]
    fn tracks_fixed_orders_through_a_ramp() {
        let (w0, a) = (100.0, 40.0); // rad/s, rad/s²
        let dt = 1e-4;
        let n = 30_000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let angle: Vec<f64> = t.iter().map(|t| w0 * t + 0.5 * a * t * t).collect();
        let signal: Vec<f64> = angle
            .iter()
            .map(|th| 0.7 * (2.0 * th).cos() + 0.2 * (10.0 * th + 1.0).sin())
            .collect();
        let tr = track(&t, &angle, &signal, 8, 20.0).unwrap();
        assert!(tr.rpm.len() > 5);
        let (o2, o3, o10) = (tr.cut(2.0), tr.cut(3.0), tr.cut(10.0));
        for b in 0..tr.rpm.len() {
            assert!((o2[b] - 0.7).abs() < 1e-3, "block {b}: order 2 {}", o2[b]);
            assert!(
                (o10[b] - 0.2).abs() < 1e-3,
                "block {b}: order 10 {}",
                o10[b]
            );
            assert!(o3[b] < 1e-3, "block {b}: order 3 {}", o3[b]);
            // the block's speed is the mean of the ramp over it
            let w = (w0 + a * tr.time_s[b]) * 60.0 / std::f64::consts::TAU;
            assert!(
                (tr.rpm[b] - w).abs() < 1e-2 * w,
                "{} against {w}",
                tr.rpm[b]
            );
        }
        assert!(tr.rpm.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn refuses_an_angle_that_does_not_increase() {
        let t = [0.0, 1.0, 2.0];
        assert!(track(&t, &[0.0, 1.0, 1.0], &[0.0; 3], 1, 4.0).is_none());
        assert!(
            track(&t, &[0.0, 0.1, 0.2], &[0.0; 3], 1, 4.0).is_none(),
            "under a block"
        );
    }
}
