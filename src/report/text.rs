//! Text helpers of every report and of the command line: significant
//! figures, aligned tables, CSV fields, HTML escaping and the `-` of a
//! missing value. One definition each; `cli` prints with them too.

/// A number with `n` significant digits, without trailing zeros, in plain
/// notation when that is short and in `e` notation otherwise.
pub fn sig(x: f64, n: usize) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let mag = x.abs().log10().floor() as i32;
    if (-4..6).contains(&mag) {
        let decimals = (n as i32 - 1 - mag).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{:.*e}", n.saturating_sub(1), x);
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// A JSON value as indented `key  value` lines (two spaces a level, the
/// values aligned in one column at any depth): objects nest, numbers get 4 significant digits, an array
/// of numbers or strings is one line, an array of objects nests under
/// `key[i]`. What `bench` and `validate` print without `--json`.
pub fn json_tree(v: &serde_json::Value, depth: usize) -> String {
    let mut out = String::new();
    tree_into(&mut out, v, depth);
    out
}

/// Where [`json_tree`]'s keys end (their indentation included).
const KEY_COLUMN: usize = 28;

fn tree_into(out: &mut String, v: &serde_json::Value, depth: usize) {
    use serde_json::Value;
    let Some(obj) = v.as_object() else { return };
    let indent = 2 * depth;
    let width = KEY_COLUMN.saturating_sub(indent);
    for (k, v) in obj {
        match v {
            Value::Object(_) => {
                out.push_str(&format!("{:indent$}{k}\n", ""));
                tree_into(out, v, depth + 1);
            }
            Value::Array(items) if items.iter().any(Value::is_object) => {
                for (i, item) in items.iter().enumerate() {
                    out.push_str(&format!("{:indent$}{k}[{i}]\n", ""));
                    tree_into(out, item, depth + 1);
                }
            }
            Value::Array(items) => {
                let shown: Vec<String> = items.iter().map(leaf).collect();
                out.push_str(&format!("{:indent$}{k:<width$}  {}\n", "", shown.join(" ")));
            }
            _ => out.push_str(&format!("{:indent$}{k:<width$}  {}\n", "", leaf(v))),
        }
    }
}

/// One scalar of [`json_tree`]: a float to 4 significant digits, a string
/// without its quotes, anything else as JSON.
fn leaf(v: &serde_json::Value) -> String {
    match (v.as_f64(), v.as_str()) {
        (Some(x), _) if !v.is_u64() && !v.is_i64() => sig(x, 4),
        (_, Some(s)) => s.to_string(),
        _ => v.to_string(),
    }
}

/// Render rows as an aligned plain-text table; `right[i]` right-aligns column `i`.
pub fn table(headers: &[&str], rows: &[Vec<String>], right: &[bool]) -> String {
    let mut widths: Vec<usize> = headers.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (i, cell) in row.iter().enumerate() {
            if i < widths.len() {
                widths[i] = widths[i].max(cell.chars().count());
            } else {
                widths.push(cell.chars().count());
            }
        }
    }
    let line = |cells: &mut dyn Iterator<Item = &str>| -> String {
        let mut out = String::new();
        for (i, cell) in cells.enumerate() {
            if i > 0 {
                out.push_str("  ");
            }
            let pad = widths[i].saturating_sub(cell.chars().count());
            if right.get(i).copied().unwrap_or(false) {
                out.push_str(&" ".repeat(pad));
                out.push_str(cell);
            } else {
                out.push_str(cell);
                out.push_str(&" ".repeat(pad));
            }
        }
        out.trim_end().to_string()
    };
    let mut out = line(&mut headers.iter().copied());
    out.push('\n');
    for row in rows {
        out.push_str(&line(&mut row.iter().map(String::as_str)));
        out.push('\n');
    }
    out
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line
/// break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `s` escaped for HTML text and attribute values.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `v` with `digits` decimals, or `null` (as in the HTML tables of fits).
pub(crate) fn num(v: Option<f64>, digits: usize) -> String {
    num_or(v, digits, "null")
}

/// `v` with `digits` decimals (in exponent form when very small or large),
/// or `missing` when it is absent or not finite.
pub(crate) fn num_or(v: Option<f64>, digits: usize, missing: &str) -> String {
    match v {
        Some(x) if x.is_finite() => {
            if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
                format!("{x:.digits$e}")
            } else {
                format!("{x:.digits$}")
            }
        }
        _ => missing.into(),
    }
}

/// `v` formatted by `f`, or `-` when it is absent.
pub(crate) fn opt<T>(v: Option<T>, f: impl FnOnce(T) -> String) -> String {
    v.map_or_else(|| "-".into(), f)
}

/// A fraction as a percentage with `decimals` decimals (`+` shown when
/// `signed`), or `-` when it is absent.
pub(crate) fn pct(v: Option<f64>, decimals: usize, signed: bool) -> String {
    opt(v, |x| {
        if signed {
            format!("{:+.decimals$} %", 100.0 * x)
        } else {
            format!("{:.decimals$} %", 100.0 * x)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.00316227766017, 4), "0.003162");
        assert_eq!(sig(0.005, 4), "0.005");
        assert_eq!(sig(400.0, 4), "400");
        assert_eq!(sig(178.885438, 4), "178.9");
        assert_eq!(sig(3.4e9, 3), "3.4e9");
        assert_eq!(sig(1.25e-7, 3), "1.25e-7");
        assert_eq!(sig(0.0, 3), "0");
    }

    #[test]
    fn tables_align() {
        let t = table(
            &["a", "bb"],
            &[
                vec!["xxx".into(), "1".into()],
                vec!["y".into(), "22".into()],
            ],
            &[false, true],
        );
        assert_eq!(t, "a    bb\nxxx   1\ny    22\n");
    }

    #[test]
    fn a_json_tree_nests_objects_and_lists_arrays() {
        let v = serde_json::json!({
            "pass": true,
            "case": {"b_eff": 0.987654, "n": 3},
            "rows": [{"x": 1.5}, {"x": 2.25}],
            "series": [1.0, 0.5],
            "kind": "shell"
        });
        let expected = [
            "case",
            "  b_eff                       0.9877",
            "  n                           3",
            "kind                          shell",
            "pass                          true",
            "rows[0]",
            "  x                           1.5",
            "rows[1]",
            "  x                           2.25",
            "series                        1 0.5",
        ];
        assert_eq!(json_tree(&v, 0), expected.join("\n") + "\n");
    }

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("a b"), "a b");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("a\rb"), "\"a\rb\"");
    }

    #[test]
    fn missing_values_and_percentages() {
        assert_eq!(pct(Some(0.01234), 2, true), "+1.23 %");
        assert_eq!(pct(Some(0.01234), 3, false), "1.234 %");
        assert_eq!(pct(None, 3, false), "-");
        assert_eq!(opt(Some(3u64), |x| x.to_string()), "3");
        assert_eq!(num_or(Some(f64::NAN), 2, "-"), "-");
        assert_eq!(num(Some(2.5e-4), 2), "2.50e-4");
    }
}
