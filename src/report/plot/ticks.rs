//! Tick values and labels, and the padded ranges of the axes.
//!
//! One tick style on every axis, log or linear: the values of [`ticks`]
//! (round values, at least a few per axis), one mesh line per labelled
//! tick and no minor lines, labels of [`tick_labeler`] (one notation per
//! axis) in one font size.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged};

/// A number for a label: plain decimals for moderate magnitudes, `a×10ⁿ`
/// otherwise.
pub(crate) fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        "0".into()
    } else if reads_as_decimal(v) {
        fmt_decimal(v)
    } else {
        fmt_power(v)
    }
}

/// Whether `v` reads well in decimals: three significant digits with at
/// most six decimals, and no more than four before the point.
fn reads_as_decimal(v: f64) -> bool {
    (1e-3..1e4).contains(&v.abs())
}

fn fmt_decimal(v: f64) -> String {
    let dec = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.dec$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `a×10ⁿ`, or `10ⁿ` when `a` is 1, the exponent in the font's
/// superscript digits.
fn fmt_power(v: f64) -> String {
    let e = v.abs().log10().floor() as i32;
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

/// The labels of one axis' ticks, all in one notation: decimals when every
/// tick reads well in them, else `a×10ⁿ` throughout (`5×10⁻⁴, 10⁻³`, not
/// `5×10⁻⁴, 0.001`); negative values with a minus sign, as in the axis
/// names, not a hyphen.
pub(crate) fn tick_labeler(ticks: &[f64]) -> impl Fn(&f64) -> String {
    let power = ticks
        .iter()
        .any(|&v| v != 0.0 && v.is_finite() && !reads_as_decimal(v));
    move |&v| {
        let s = if v == 0.0 || !v.is_finite() {
            "0".into()
        } else if power {
            fmt_power(v)
        } else {
            fmt_decimal(v)
        };
        s.replace('-', "−")
    }
}

/// An axis whose ticks are `ticks`, log or linear alike (plotters'
/// `with_key_points` on a linear range loses the value formatter the mesh
/// needs); it has no light points, so no minor mesh lines.
pub(crate) struct Ticked<R> {
    inner: R,
    ticks: Vec<f64>,
}

/// The axis `range` (`lo..hi` or `(lo..hi).log_scale()`) with `ticks`.
pub(crate) fn ticked<A: AsRangedCoord<Value = f64>>(
    range: A,
    ticks: &[f64],
) -> Ticked<A::CoordDescType> {
    Ticked {
        inner: range.into(),
        ticks: ticks.to_vec(),
    }
}

impl<R: Ranged<ValueType = f64>> Ranged for Ticked<R> {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }

    fn axis_pixel_range(&self, limit: (i32, i32)) -> Range<i32> {
        self.inner.axis_pixel_range(limit)
    }
}

/// The ticks of an axis on `[lo, hi]`, log or linear.
pub(crate) fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        log_ticks(lo, hi)
    } else {
        linear_ticks(lo, hi, 6)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(ticks: &[f64]) -> Vec<String> {
        let f = tick_labeler(ticks);
        ticks.iter().map(f).collect()
    }

    #[test]
    fn an_axis_keeps_one_notation() {
        assert_eq!(labels(&[5e-4, 1e-3, 2e-3]), ["5×10⁻⁴", "10⁻³", "2×10⁻³"]);
        assert_eq!(labels(&[1.0, 10.0, 100.0]), ["1", "10", "100"]);
        assert_eq!(labels(&[1e2, 1e4]), ["10²", "10⁴"]);
        assert_eq!(labels(&[-0.5, 0.0, 0.5]), ["−0.5", "0", "0.5"]);
        assert_eq!(labels(&[-2e-5, 0.0]), ["−2×10⁻⁵", "0"]);
        // a label elsewhere still picks its notation by itself
        assert_eq!(
            (fmt_num(5e-4), fmt_num(1e-3)),
            ("5×10⁻⁴".into(), "0.001".into())
        );
    }
}
