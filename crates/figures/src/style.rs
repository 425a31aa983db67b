//! The house style every figure shares: the [`crate::figure!`] macro that draws one figure to
//! PNG and SVG, the axis ranges and tick labels, the series palette and the viridis colour map.
//! [`crate::plot`], [`crate::campbell`] and [`crate::orders`] draw with these; this module
//! imports none of them.

use plotters::prelude::*;

/// Draws one figure twice, to `DIR/STEM.png` and `DIR/STEM.svg`: `figure!(dir, stem, size,
/// |root| { ... })` where the body draws on `root` (a `DrawingArea`) and evaluates to
/// `anyhow::Result<()>`. Returns `anyhow::Result<Vec<PathBuf>>` of the two files.
#[macro_export]
macro_rules! figure {
    ($dir:expr, $stem:expr, $size:expr, |$root:ident| $body:block) => {{
        let dir: &std::path::Path = $dir;
        let png = dir.join(format!("{}.png", $stem));
        let svg = dir.join(format!("{}.svg", $stem));
        let result: anyhow::Result<Vec<std::path::PathBuf>> = (|| {
            {
                let $root = plotters::prelude::BitMapBackend::new(&png, $size).into_drawing_area();
                $root.fill(&plotters::prelude::WHITE)?;
                let r: anyhow::Result<()> = $body;
                r?;
                $root.present()?;
            }
            {
                let $root = plotters::prelude::SVGBackend::new(&svg, $size).into_drawing_area();
                $root.fill(&plotters::prelude::WHITE)?;
                let r: anyhow::Result<()> = $body;
                r?;
                $root.present()?;
            }
            Ok(vec![png.clone(), svg.clone()])
        })();
        anyhow::Context::with_context(result, || format!("cannot draw {}", png.display()))
    }};
}

/// (lo, hi) of the finite values, padded by 5 % of the span; widened to ±5 % of the value
/// when flat, that is when the values agree to one part in a million (a variation below
/// that is rounding, not an effect worth a twelve-digit axis).
pub(crate) fn range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi - lo > 1e-6 * lo.abs().max(hi.abs()) {
        0.05 * (hi - lo)
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

/// Tick labels with few significant digits, scientific when small or large.
pub(crate) fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// (min, max) of the finite values, `None` when there is none.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Tick-label formatter for an axis spanning `lo..hi`: as many digits as the tick spacing
/// (about a tenth of the span) needs, and exactly `0` for a tick that is zero up to rounding
/// (plotters places ticks by repeated addition, so a zero tick can arrive as `-1.1e-16`).
pub(crate) fn axis_ticks(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs();
    let step = if span > 0.0 && span.is_finite() {
        span / 10.0
    } else if lo != 0.0 && lo.is_finite() {
        lo.abs() / 10.0
    } else {
        0.1
    };
    // the power of ten of the spacing's leading digit
    let step_exp = step.log10().floor() as i32;
    let mag = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&mag);
    move |v: &f64| {
        let v = *v;
        if !v.is_finite() {
            return format!("{v}");
        }
        if v.abs() < 1e-6 * step {
            return "0".into();
        }
        if scientific {
            let digits = (v.abs().log10().floor() as i32 - step_exp).clamp(0, 12) as usize;
            let s = format!("{v:.digits$e}");
            match s.split_once('e') {
                Some((m, e)) if m.contains('.') => {
                    format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
                }
                _ => s,
            }
        } else {
            let decimals = (-step_exp).clamp(0, 12) as usize;
            let s = format!("{v:.decimals$}");
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        }
    }
}

/// Colours of successive series (and of successive orders in the order figures).
pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Viridis colour map at u in [0, 1] (piecewise linear between five stops).
pub(crate) fn viridis(u: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = u * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let l = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(l(a.0, b.0), l(a.1, b.1), l(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rounding_residue_at_zero_is_labelled_zero() {
        let f = axis_ticks(-0.6, 0.6);
        assert_eq!(f(&-1.11e-16), "0");
        assert_eq!(f(&0.2), "0.2");
        assert_eq!(f(&-0.4), "-0.4");
    }

    #[test]
    fn labels_carry_the_digits_the_spacing_needs() {
        // a narrow band far from zero: the third decimal matters
        let f = axis_ticks(-4.566, -4.534);
        assert_eq!(f(&-4.535), "-4.535");
        assert_eq!(f(&-4.54), "-4.54");
        // large values: no spurious decimals
        let f = axis_ticks(4150.0, 4420.0);
        assert_eq!(f(&4200.0), "4200");
        // small values in scientific notation, distinct at the spacing
        let f = axis_ticks(4.80e-8, 4.90e-8);
        assert_eq!(f(&4.85e-8), "4.85e-8");
        assert_ne!(f(&4.84e-8), f(&4.85e-8));
        assert_eq!(f(&4.8e-8), "4.8e-8");
        // a flat axis still gets a usable format
        let f = axis_ticks(2.0, 2.0);
        assert_eq!(f(&2.0), "2");
    }
}
