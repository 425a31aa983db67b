//! Amplitude spectra of sampled time series.

/// Single-sided amplitude spectrum of uniformly sampled `v` (mean removed): (f in Hz, |A|).
pub fn amplitude_spectrum(v: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = v.len();
    if n < 2 {
        return (Vec::new(), Vec::new());
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = v
        .iter()
        .map(|x| rustfft::num_complex::Complex::new(x - mean, 0.0))
        .collect();
    rustfft::FftPlanner::new()
        .plan_fft_forward(n)
        .process(&mut buf);
    let half = n / 2 + 1;
    let f = (0..half).map(|k| k as f64 / (n as f64 * dt)).collect();
    let a = (0..half)
        .map(|k| {
            let s = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            s * buf[k].norm() / n as f64
        })
        .collect();
    (f, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectrum_of_two_tones_gives_their_amplitudes_at_their_frequencies() {
        // 0.4 s at 10 kHz (the window of a default simulation sampled every 10th step):
        // 50 Hz and 250 Hz fall on bins 20 and 100; a 3.0 offset is removed.
        let (n, dt) = (4000usize, 1.0e-4);
        let v: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                3.0 + 0.55 * (2.0 * std::f64::consts::PI * 50.0 * t).sin()
                    + 0.1 * (2.0 * std::f64::consts::PI * 250.0 * t + 0.3).cos()
            })
            .collect();
        let (f, a) = amplitude_spectrum(&v, dt);
        assert_eq!(f.len(), n / 2 + 1);
        assert!((f[1] - 2.5).abs() < 1e-12, "resolution 1/(n·dt) = 2.5 Hz");
        assert!((f[20] - 50.0).abs() < 1e-9 && (f[100] - 250.0).abs() < 1e-9);
        assert!((a[20] - 0.55).abs() < 1e-12, "{}", a[20]);
        assert!((a[100] - 0.1).abs() < 1e-12, "{}", a[100]);
        assert!(a[0].abs() < 1e-12, "mean removed: {}", a[0]);
        let leak = a
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != 20 && *k != 100)
            .map(|(_, x)| *x)
            .fold(0.0, f64::max);
        assert!(leak < 1e-12, "{leak}");
    }
}
