//! Tick values and labels, and the padded ranges of the axes.

/// Tick label: plain decimals for moderate magnitudes, `a×10ⁿ` otherwise.
pub(crate) fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let dec = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.dec$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        let sup: String = e
            .to_string()
            .chars()
            .map(|c| match c {
                '-' => '⁻',
                '0' => '⁰',
                '1' => '¹',
                '2' => '²',
                '3' => '³',
                '4' => '⁴',
                '5' => '⁵',
                '6' => '⁶',
                '7' => '⁷',
                '8' => '⁸',
                _ => '⁹',
            })
            .collect();
        if (m.abs() - 1.0).abs() < 1e-6 {
            format!("{}10{sup}", if m < 0.0 { "-" } else { "" })
        } else {
            format!("{}×10{sup}", fmt_num(m))
        }
    }
}

/// Tick values of a log axis on `[lo, hi]`: 1-2-3-…-9 within a decade, 1-2-5
/// up to 2.5 decades, every decade up to 7, every other decade beyond, so
/// that a short range still gets several labels.
pub(crate) fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return vec![];
    }
    let decades = (hi / lo).log10();
    if decades < 1.0 {
        // within a decade, evenly spaced round values read best (and do
        // not leave a narrow range with a single label)
        return linear_ticks(lo, hi, 6);
    }
    let (mantissas, step): (&[f64], i32) = if decades < 2.5 {
        (&[1.0, 2.0, 5.0], 1)
    } else if decades < 7.0 {
        (&[1.0], 1)
    } else {
        (&[1.0], 2)
    };
    let e0 = lo.log10().floor() as i32;
    let e1 = hi.log10().ceil() as i32;
    let mut out = Vec::new();
    let mut e = e0;
    while e <= e1 {
        for &m in mantissas {
            let v = m * 10f64.powi(e);
            if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                out.push(v);
            }
        }
        e += step;
    }
    out
}

/// About `target` round values (1, 2, 2.5 or 5 times a power of ten apart)
/// in `[lo, hi]`.
pub(crate) fn linear_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let raw = (hi - lo) / target.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return vec![];
    }
    let e = raw.log10().floor() as i32;
    let mag = 10f64.powi(e);
    let m = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&m| m * mag >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0);
    // k m 10^e, dividing by 10^-e for negative e so that 0.6 is 6 / 10
    // (the nearest double), not 6 * 0.1
    let value = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * mag
        }
    };
    let mut out = Vec::new();
    let mut k = (lo / (m * mag)).ceil();
    while value(k) <= hi * (1.0 + 1e-12) {
        out.push(value(k));
        k += 1.0;
    }
    out
}

pub(crate) fn range_of(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // at least a factor of two, so a single point or a tight cluster
        // still gets labelled ticks
        if hi / lo < 2.0 {
            let c = (lo * hi).sqrt();
            (lo, hi) = (c / std::f64::consts::SQRT_2, c * std::f64::consts::SQRT_2);
        }
        let span = (hi / lo).ln();
        let pad = (0.06 * span).exp();
        (lo / pad, hi * pad)
    } else {
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.06 * span, hi + 0.06 * span)
    }
}
