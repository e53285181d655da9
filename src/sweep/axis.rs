//! The axes of a block: a number, a list, or `{ values | linspace |
//! logspace = ... }`, each value in the axis parameter's domain, expanded
//! into points that remember their key and span for later messages.

use toml::de::{DeTable, DeValue};

use super::{type_name, Node, Parser, Point, SweepError, MAX_JOBS};
use crate::experiment::params::{Param, Value};

impl Parser<'_> {
    /// An axis of a block: one number, a list, or a one-key table
    /// (`values`, `linspace`, `logspace`).
    pub(super) fn axis(
        &self,
        key: &str,
        axis: &Param,
        v: &Node<'_>,
    ) -> Result<Vec<Point>, SweepError> {
        match v.get_ref() {
            DeValue::Integer(_) | DeValue::Float(_) => {
                let x = self.axis_value(key, axis, v)?;
                Ok(vec![Point::at(x, key.to_string(), v.span())])
            }
            DeValue::Array(items) => self.axis_list(key, axis, items, v),
            DeValue::Table(t) => self.axis_table(key, axis, t, v),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!(
                    "expected {}, a list, or a table {{ values = [...] }}, {{ linspace = [first, last, count] }} or {{ logspace = [first, last, count] }}, got {}",
                    axis.spec.what,
                    type_name(other)
                ),
            )),
        }
    }

    /// One value of an axis, in its domain.
    fn axis_value(&self, key: &str, axis: &Param, v: &Node<'_>) -> Result<f64, SweepError> {
        match self.param_value(key, axis, v)? {
            Value::Real(x) => Ok(x),
            other => unreachable!("an axis holds numbers, got {other:?}"),
        }
    }

    /// A list of axis values under `key` (`outer`: the axis's value, whose
    /// span an empty list is reported at).
    fn axis_list(
        &self,
        key: &str,
        axis: &Param,
        items: &[Node<'_>],
        outer: &Node<'_>,
    ) -> Result<Vec<Point>, SweepError> {
        if items.is_empty() {
            return Err(self.err(
                key,
                Some(&outer.span()),
                "expected a non-empty list of values, got an empty one",
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                let ik = format!("{key}[{i}]");
                let x = self.axis_value(&ik, axis, item)?;
                Ok(Point::at(x, ik, item.span()))
            })
            .collect()
    }

    /// An axis written as a table of exactly one of `values`, `linspace`,
    /// `logspace`.
    fn axis_table(
        &self,
        key: &str,
        axis: &Param,
        t: &DeTable<'_>,
        v: &Node<'_>,
    ) -> Result<Vec<Point>, SweepError> {
        let mut entries = t.iter();
        let (Some((k, spec)), None) = (entries.next(), entries.next()) else {
            return Err(self.err(
                key,
                Some(&v.span()),
                "expected exactly one of `values`, `linspace`, `logspace`",
            ));
        };
        let form = k.get_ref().as_ref();
        let fk = format!("{key}.{form}");
        match form {
            "values" => self.axis_list(&fk, axis, self.array(&fk, spec)?, v),
            "linspace" | "logspace" => {
                let (a, b, n) = self.axis_range(&fk, axis, spec)?;
                let values = spaced(form == "linspace", a, b, n);
                Ok(values
                    .into_iter()
                    .map(|x| Point::at(x, fk.clone(), spec.span()))
                    .collect())
            }
            _ => Err(self.err(
                &fk,
                Some(&k.span()),
                "unknown key; expected one of values, linspace, logspace",
            )),
        }
    }

    /// `[first, last, count]` of a `linspace` or `logspace` under `fk`:
    /// values in the axis's domain, a count in `1..=MAX_JOBS`, and first
    /// and last equal exactly when the count is 1.
    fn axis_range(
        &self,
        fk: &str,
        axis: &Param,
        spec: &Node<'_>,
    ) -> Result<(f64, f64, usize), SweepError> {
        let items = self.array(fk, spec)?;
        if items.len() != 3 {
            return Err(self.err(
                fk,
                Some(&spec.span()),
                format!("expected [first, last, count], got {} items", items.len()),
            ));
        }
        let a = self.axis_value(&format!("{fk}[0]"), axis, &items[0])?;
        let b = self.axis_value(&format!("{fk}[1]"), axis, &items[1])?;
        let nk = format!("{fk}[2]");
        let n = self.integer(&nk, &items[2], "a point count (integer >= 1)")?;
        if n < 1 || n as usize > MAX_JOBS {
            return Err(self.err(
                &nk,
                Some(&items[2].span()),
                format!("expected a point count in 1..={MAX_JOBS}, got {n}"),
            ));
        }
        let n = n as usize;
        if n == 1 && a != b {
            return Err(self.err(
                &nk,
                Some(&items[2].span()),
                format!(
                    "a count of 1 needs first == last, got {a} and {b}; use `values = [{a}]` for one point"
                ),
            ));
        }
        if n > 1 && a == b {
            return Err(self.err(
                fk,
                Some(&spec.span()),
                format!("expected first != last for {n} points, got {a} twice"),
            ));
        }
        Ok((a, b, n))
    }
}

/// Round to 12 significant digits, so computed grid points do not depend on
/// the last bits of `powf` and print as written.
fn round12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// `n` points from `a` to `b`, evenly spaced (`linear`) or in geometric
/// progression, the inner ones rounded to 12 significant digits and the
/// ends exactly `a` and `b`.
fn spaced(linear: bool, a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if i == 0 {
                a
            } else if i == n - 1 {
                b
            } else {
                let f = i as f64 / (n - 1) as f64;
                round12(if linear {
                    a + (b - a) * f
                } else {
                    a * (b / a).powf(f)
                })
            }
        })
        .collect()
}
