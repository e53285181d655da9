//! Canonical job identity: a hash of the canonical JSON of a job's parameters.
//!
//! Canonical JSON here means: the value `serde_json::to_value` gives for the
//! parameters, written with object keys in byte-wise sorted order (whatever
//! map type `serde_json` was built with), no whitespace, strings escaped by
//! `serde_json`, and numbers in `serde_json`'s own form, which for `f64` is the
//! shortest string that parses back to the same bits (`0.1` stays `0.1`,
//! `0.1 + 0.2` is `0.30000000000000004`, `60.0` is `60.0`). The job id is the
//! first 16 bytes of the SHA-256 of that text, as 32 lower-case hex digits.
//!
//! For the parameter types used here this text equals Python's
//! `json.dumps(params, sort_keys=True, separators=(",", ":"))`, so ids can be
//! recomputed outside Rust.

use serde::Serialize;
use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::experiment::SampleParams;

/// Length of a job id in hex digits.
pub const JOB_ID_LEN: usize = 32;

/// Canonical JSON text of any serialisable value (sorted keys, no spaces).
pub fn canonical_json<T: Serialize>(value: &T) -> Result<String, serde_json::Error> {
    let v = serde_json::to_value(value)?;
    let mut out = String::new();
    write_canonical(&v, &mut out)?;
    Ok(out)
}

fn write_canonical(v: &Value, out: &mut String) -> Result<(), serde_json::Error> {
    match v {
        Value::Null | Value::Bool(_) | Value::Number(_) | Value::String(_) => {
            out.push_str(&serde_json::to_string(v)?);
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(item, out)?;
            }
            out.push(']');
        }
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&serde_json::to_string(k)?);
                out.push(':');
                write_canonical(&map[k], out)?;
            }
            out.push('}');
        }
    }
    Ok(())
}

/// Hash of a canonical JSON text: first 16 bytes of SHA-256, lower-case hex.
pub fn hash_canonical(canonical: &str) -> String {
    let digest = Sha256::digest(canonical.as_bytes());
    let mut s = String::with_capacity(JOB_ID_LEN);
    for b in &digest[..JOB_ID_LEN / 2] {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// Canonical JSON of a job's parameters (what the `jobs.params_json` column holds).
pub fn params_json(params: &SampleParams) -> String {
    // SampleParams holds only numbers, strings, booleans and a list of numbers:
    // serialisation to a JSON value cannot fail (non-finite floats become null,
    // and validation refuses them before any job is made).
    canonical_json(params).expect("SampleParams serialises to JSON")
}

/// The canonical job id of a job's parameters.
pub fn job_id(params: &SampleParams) -> String {
    hash_canonical(&params_json(params))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn keys_are_sorted_at_every_level() {
        let v = json!({"b": 1, "a": {"d": [1.5, {"z": true, "y": null}], "c": "x"}});
        assert_eq!(
            canonical_json(&v).unwrap(),
            r#"{"a":{"c":"x","d":[1.5,{"y":null,"z":true}]},"b":1}"#
        );
    }

    #[test]
    fn field_order_is_irrelevant() {
        // The same object built in two insertion orders (which differ under
        // serde_json's `preserve_order`) gives the same text and hash.
        let mut m1 = serde_json::Map::new();
        m1.insert("tension".into(), json!(0.005));
        m1.insert("h_over_w".into(), json!(0.01));
        let mut m2 = serde_json::Map::new();
        m2.insert("h_over_w".into(), json!(0.01));
        m2.insert("tension".into(), json!(0.005));
        let (a, b) = (Value::Object(m1), Value::Object(m2));
        assert_eq!(canonical_json(&a).unwrap(), canonical_json(&b).unwrap());
        assert_eq!(
            hash_canonical(&canonical_json(&a).unwrap()),
            hash_canonical(&canonical_json(&b).unwrap())
        );
        // A struct and a map with the same content agree too.
        let p = SampleParams::default();
        let v = serde_json::to_value(&p).unwrap();
        let mut reversed = serde_json::Map::new();
        let mut keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
        keys.reverse();
        for k in keys {
            reversed.insert(k.clone(), v[&k].clone());
        }
        assert_eq!(
            canonical_json(&Value::Object(reversed)).unwrap(),
            params_json(&p)
        );
    }

    #[test]
    fn floats_are_shortest_round_trip() {
        let sum = 0.1 + 0.2;
        assert_eq!(canonical_json(&json!(sum)).unwrap(), "0.30000000000000004");
        assert_eq!(canonical_json(&json!(0.3)).unwrap(), "0.3");
        assert_eq!(canonical_json(&json!(60.0)).unwrap(), "60.0");
        assert_eq!(
            canonical_json(&json!(1.0 / 3.0)).unwrap(),
            "0.3333333333333333"
        );
        let p1 = SampleParams {
            tension: 0.1 + 0.2,
            ..Default::default()
        };
        let p2 = SampleParams {
            tension: 0.3,
            ..Default::default()
        };
        assert_ne!(job_id(&p1), job_id(&p2));
        // And the JSON parses back to the same bits.
        let back: SampleParams = serde_json::from_str(&params_json(&p1)).unwrap();
        assert_eq!(back.tension.to_bits(), p1.tension.to_bits());
    }

    #[test]
    fn id_is_stable_and_sensitive() {
        // The reference ribbon at the tension that was the default when the
        // guard was computed (the default is 0.002 since).
        let p = SampleParams {
            tension: 0.005,
            ..SampleParams::default()
        };
        assert_eq!(job_id(&p), job_id(&p.clone()));
        assert_eq!(job_id(&p).len(), JOB_ID_LEN);
        assert!(job_id(&p).chars().all(|c| c.is_ascii_hexdigit()));
        // Regression guard, computed once from this implementation: a change
        // here silently orphans every stored job, so it must be deliberate.
        assert_eq!(job_id(&p), DEFAULT_PARAMS_ID);
        let mut q = p.clone();
        q.seed = 2;
        assert_ne!(job_id(&p), job_id(&q));
        let mut r = p.clone();
        r.stress_alphas.reverse();
        assert_ne!(job_id(&p), job_id(&r));
    }

    proptest::proptest! {
        /// Any finite parameters survive the trip through their canonical
        /// JSON bit for bit, so the stored `params_json` gives back the same id.
        #[test]
        fn canonical_json_round_trips(
            h in 1e-6f64..0.999,
            t in proptest::num::f64::POSITIVE | proptest::num::f64::NORMAL,
            nodes in 50usize..2_000_000,
            seed in 0u64..(i64::MAX as u64),
            alphas in proptest::collection::vec(0.0f64..1e4, 0..6),
        ) {
            let p = SampleParams {
                h_over_w: h,
                tension: t,
                nodes,
                seed,
                stress_alphas: alphas,
                ..Default::default()
            };
            let text = params_json(&p);
            let back: SampleParams = serde_json::from_str(&text).unwrap();
            proptest::prop_assert_eq!(back.tension.to_bits(), p.tension.to_bits());
            proptest::prop_assert_eq!(&back, &p);
            proptest::prop_assert_eq!(job_id(&back), job_id(&p));
            proptest::prop_assert_eq!(params_json(&back), text);
        }
    }

    /// Computed once from this implementation, and cross-checked with Python:
    /// `hashlib.sha256(json.dumps(p, sort_keys=True, separators=(",", ":"))
    /// .encode()).hexdigest()[:32]` gives the same id for the default params
    /// (recomputed when the default `alpha_max` became 150).
    const DEFAULT_PARAMS_ID: &str = "c8e3f2e6b29cf3668e3a561bc46f4e71"; // T = 0.005
}
