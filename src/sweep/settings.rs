//! The keys of `[fixed]` and of a block's overrides, read by the parameter
//! table (`experiment::params::PARAMS`): every parameter whose item says
//! `InSweep::Setting` is a key, parsed by its domain, with the table's
//! words for what was expected.

use std::collections::HashMap;

use toml::de::DeValue;
use toml::Spanned;

use super::{Node, Origin, Parser, SweepError};
use crate::experiment::params::{Domain, InSweep, Param, Value, MAX_NODES, MIN_NODES, PARAMS};
use crate::experiment::SampleParams;

/// What a key sets: a value, or `nodes = "auto"` (a count chosen later).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Set {
    To(Value),
    AutoNodes,
}

/// The settings of `[fixed]` or of a block's overrides, in file order.
#[derive(Debug, Clone, Default)]
pub(super) struct Settings {
    values: Vec<(&'static Param, Set)>,
    /// Where each parameter was set, by name.
    pub(super) origins: HashMap<&'static str, Origin>,
}

impl Settings {
    /// Whether these settings give parameter `name`.
    pub(super) fn has(&self, name: &str) -> bool {
        self.values.iter().any(|(p, _)| p.name == name)
    }

    /// Whether these settings give `nodes = "auto"`.
    pub(super) fn auto_nodes(&self) -> bool {
        self.values.iter().any(|(_, s)| *s == Set::AutoNodes)
    }

    fn put(&mut self, param: &'static Param, set: Set) {
        self.values.retain(|(p, _)| p.name != param.name);
        self.values.push((param, set));
    }

    /// Write these settings over `p`; `auto` tracks whether the node count
    /// is still to be chosen (`nodes = "auto"` in this or an earlier layer).
    pub(super) fn apply(&self, p: &mut SampleParams, auto: &mut bool) {
        for (param, set) in &self.values {
            match set {
                Set::AutoNodes => *auto = true,
                Set::To(v) => {
                    (param.set)(p, v);
                    if matches!(param.spec.domain, Domain::Nodes) {
                        *auto = false;
                    }
                }
            }
        }
    }
}

/// The keys a sweep sets per job, in table order.
fn setting_keys() -> impl Iterator<Item = &'static str> {
    PARAMS
        .iter()
        .filter(|p| p.spec.sweep == InSweep::Setting)
        .map(|p| p.name)
}

/// The three axes of a block, in table order (`h_over_w`, `width`, `tension`).
pub(super) fn axes() -> [&'static Param; 3] {
    let axes: Vec<&'static Param> = PARAMS
        .iter()
        .filter(|p| p.spec.sweep == InSweep::Axis)
        .collect();
    axes.try_into()
        .unwrap_or_else(|_| panic!("three axes in the parameter table"))
}

/// Whether `name` is an axis.
pub(super) fn is_axis(name: &str) -> bool {
    axes().iter().any(|a| a.name == name)
}

/// Keys of a block that stay single when written as a TOML array (a list
/// of values is their value, not a list of variants).
pub(super) fn array_valued(name: &str) -> bool {
    Param::named(name).is_some_and(|p| matches!(p.spec.domain, Domain::Reals { .. }))
}

/// `[fixed]`'s keys besides the settings.
const SEED_KEYS: &[&str] = &["seed", "replicas"];

impl Parser<'_> {
    /// One fixed physics/numerics key, in `[fixed]` or as a block override.
    pub(super) fn setting(
        &self,
        s: &mut Settings,
        key: &str,
        name: &str,
        k: &Spanned<toml::de::DeString<'_>>,
        v: &Node<'_>,
        in_fixed: bool,
    ) -> Result<(), SweepError> {
        let Some(param) = Param::named(name).filter(|p| p.spec.sweep == InSweep::Setting) else {
            let mut expected: Vec<&str> = Vec::new();
            if in_fixed {
                expected.extend(setting_keys());
                expected.extend(SEED_KEYS);
            } else {
                expected.extend(axes().iter().map(|a| a.name));
                expected.extend(setting_keys());
            }
            let hint = if !in_fixed && SEED_KEYS.contains(&name) {
                " (seeds and replicas are set once, in [fixed])"
            } else {
                ""
            };
            return Err(self.err(
                key,
                Some(&k.span()),
                format!("unknown key{hint}; expected one of {}", expected.join(", ")),
            ));
        };
        let set = match param.spec.domain {
            Domain::Nodes => self.node_count(key, param, v)?,
            _ => Set::To(self.param_value(key, param, v)?),
        };
        s.put(param, set);
        s.origins.insert(
            param.name,
            Origin {
                key: key.to_string(),
                span: v.span(),
            },
        );
        Ok(())
    }

    /// A value of `param`, parsed and checked by its domain.
    pub(super) fn param_value(
        &self,
        key: &str,
        param: &Param,
        v: &Node<'_>,
    ) -> Result<Value, SweepError> {
        let what = param.spec.what;
        let domain = param.spec.domain;
        let outside = |x: &dyn std::fmt::Display| {
            self.err(key, Some(&v.span()), format!("expected {what}, got {x}"))
        };
        Ok(match domain {
            Domain::Real { .. } => {
                let x = self.number(key, v, what)?;
                if !domain.holds(x) {
                    return Err(outside(&x));
                }
                Value::Real(x)
            }
            Domain::Count { lo, hi } => {
                let n = self.integer(key, v, what)?;
                match u64::try_from(n) {
                    Ok(c) if (lo..=hi).contains(&c) => Value::Count(c),
                    _ => return Err(outside(&n)),
                }
            }
            Domain::Bool => Value::Bool(self.boolean(key, v)?),
            Domain::Choice(_) => {
                let word = self.string(key, v)?;
                (param.parse_word)(&word).map_err(|e| self.err(key, Some(&v.span()), e))?
            }
            Domain::Reals { plural, .. } => {
                let items = self.array(key, v)?;
                let mut out: Vec<f64> = Vec::with_capacity(items.len());
                for (i, item) in items.iter().enumerate() {
                    let ik = format!("{key}[{i}]");
                    let a = self.number(&ik, item, what)?;
                    let fail = |m: String| self.err(&ik, Some(&item.span()), m);
                    if !domain.holds(a) {
                        return Err(fail(format!("expected {what}, got {a}")));
                    }
                    if out.contains(&a) {
                        return Err(fail(format!("expected distinct {plural}, got {a} twice")));
                    }
                    out.push(a);
                }
                Value::Reals(out)
            }
            Domain::Nodes => return Err(outside(&"a node count")),
        })
    }

    /// `nodes = N` (in `MIN_NODES..=MAX_NODES`; the mesh's floor is checked with
    /// the whole job) or `nodes = "auto"`.
    fn node_count(&self, key: &str, param: &Param, v: &Node<'_>) -> Result<Set, SweepError> {
        let what = param.spec.what;
        if let DeValue::String(m) = v.get_ref() {
            if m.as_ref() != "auto" {
                return Err(self.err(
                    key,
                    Some(&v.span()),
                    format!("expected {what} or \"auto\", got a string \"{m}\""),
                ));
            }
            return Ok(Set::AutoNodes);
        }
        let n = self.integer(key, v, &format!("{what} or \"auto\""))?;
        match u64::try_from(n) {
            Ok(c) if (MIN_NODES as u64..=MAX_NODES as u64).contains(&c) => {
                Ok(Set::To(Value::Count(c)))
            }
            _ => Err(self.err(key, Some(&v.span()), format!("expected {what}, got {n}"))),
        }
    }
}
