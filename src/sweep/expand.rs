//! Expansion of the checked blocks into jobs: the count (refused above
//! `MAX_JOBS` before anything is built), every combination of axis
//! points, variants and replicas, `nodes = "auto"` resolved, each job
//! checked whole and its id distinct from the others'.

use std::collections::HashMap;
use std::ops::Range;

use super::settings::Settings;
use super::{axes, job_id, Block, Fixed, Job, Origin, Parser, Point, SweepError, MAX_JOBS};
use crate::experiment::params::{continuum_refuses, Param, ParamError, Value};
use crate::experiment::resolution;
use crate::experiment::{Method, SampleParams};

/// The node counts `nodes = "auto"` chose so far in one sweep, by the
/// parameters they depend on (one continuum prediction per ribbon).
#[derive(Default)]
struct AutoSizing {
    chosen: HashMap<[u64; 6], usize>,
}

impl AutoSizing {
    fn nodes(&mut self, p: &SampleParams, target: f64) -> Result<usize, String> {
        let key = [
            p.h_over_w.to_bits(),
            p.tension.to_bits(),
            p.poisson.to_bits(),
            (p.length / p.width).to_bits(),
            target.to_bits(),
            (p.mesh as u64) << 8 | p.stretch as u64,
        ];
        if let Some(&n) = self.chosen.get(&key) {
            return Ok(n);
        }
        let n = resolution::auto_nodes(p, target)?.nodes;
        self.chosen.insert(key, n);
        Ok(n)
    }
}

fn describe(p: &SampleParams) -> String {
    format!(
        "h_over_w = {}, width = {}, tension = {}, seed = {}",
        p.h_over_w, p.width, p.tension, p.seed
    )
}

impl Parser<'_> {
    /// The number of jobs the blocks expand to, counted before expanding:
    /// a product of many axes and lists is refused at once, without
    /// building any of it (the error names the largest block).
    pub(super) fn job_count(
        &self,
        blocks: &[Block<'_, '_>],
        replicas: u64,
    ) -> Result<usize, SweepError> {
        let counts: Vec<(u128, String)> = blocks.iter().map(|b| b.count(replicas)).collect();
        let total = counts.iter().fold(0u128, |t, (n, _)| t.saturating_add(*n));
        if total > MAX_JOBS as u128 {
            let (i, (n, factors)) = counts
                .iter()
                .enumerate()
                .max_by_key(|(i, (n, _))| (*n, std::cmp::Reverse(*i)))
                .expect("at least one block");
            let b = &blocks[i];
            let alone = if *n == total {
                String::new()
            } else {
                format!(" ({n} from `{}` alone)", b.name)
            };
            return Err(self.err(
                &b.name,
                Some(&b.span),
                format!(
                    "expected at most {MAX_JOBS} jobs in one sweep, this sweep expands to {total}{alone}: `{}` multiplies {factors}",
                    b.name
                ),
            ));
        }
        Ok(total as usize)
    }

    /// Every job of the blocks, in order (block, then `h_over_w`, `width`,
    /// `tension`, variant and replica, the last fastest); no two alike.
    pub(super) fn expand(
        &self,
        blocks: &[Block<'_, '_>],
        fixed: &Fixed,
        total: usize,
    ) -> Result<Vec<Job>, SweepError> {
        let mut sizing = AutoSizing::default();
        let mut jobs = Vec::with_capacity(total);
        let mut seen: HashMap<String, String> = HashMap::with_capacity(total);
        for b in blocks {
            let variants = self.variants(b)?;
            for h in &b.axes[0] {
                for w in &b.axes[1] {
                    for t in &b.axes[2] {
                        for variant in &variants {
                            for r in 0..fixed.replicas {
                                let p = self.job(fixed, variant, [h, w, t], r, &mut sizing)?;
                                let id = job_id(&p);
                                self.distinct(&mut seen, b, &id, &p)?;
                                jobs.push(Job { id, params: p });
                            }
                        }
                    }
                }
            }
        }
        Ok(jobs)
    }

    /// One job: the fixed parameters, a block's variant, one point of its
    /// axes and replica `r`; its node count resolved, checked, and (a
    /// dynamic job) with its dynamic defaults written out, which its id
    /// carries.
    fn job(
        &self,
        fixed: &Fixed,
        variant: &Settings,
        point: [&Point; 3],
        r: u64,
        sizing: &mut AutoSizing,
    ) -> Result<SampleParams, SweepError> {
        let mut p = fixed.base.clone();
        let mut auto = fixed.auto;
        variant.apply(&mut p, &mut auto);
        for (axis, point) in axes().iter().zip(point) {
            (axis.set)(&mut p, &Value::Real(point.value));
        }
        p.seed = fixed.seed + r;
        let axis_origins = point.map(|pt| &pt.origin);
        self.continuum_keys(&p, variant, fixed)?;
        self.resolve_nodes(&mut p, auto, (variant, &fixed.settings, fixed.auto), sizing)?;
        self.check_job(&p, variant, &fixed.settings, axis_origins)?;
        if !p.method.is_quasistatic() {
            let method = p.method;
            p = p.with_method(method);
        }
        Ok(p)
    }

    /// Refuse a job whose id an earlier one of the sweep has (`seen`: id
    /// to where that one was); remember this one.
    fn distinct(
        &self,
        seen: &mut HashMap<String, String>,
        b: &Block<'_, '_>,
        id: &str,
        p: &SampleParams,
    ) -> Result<(), SweepError> {
        let here = format!("{} ({})", b.name, describe(p));
        if let Some(first) = seen.get(id) {
            return Err(self.err(
                &b.name,
                Some(&b.span),
                format!(
                    "duplicate point: {here} has the same parameters as {first}; expected every job to be distinct"
                ),
            ));
        }
        seen.insert(id.to_string(), here);
        Ok(())
    }

    /// Refuse, where it was written, a key a `method = "continuum"` job
    /// would ignore (even one set to its default), `nodes = "auto"`
    /// included, and more than one replica: the strip has no mesh, solver,
    /// protocol or random choice, so none of them may be dropped silently.
    fn continuum_keys(
        &self,
        p: &SampleParams,
        block: &Settings,
        fixed: &Fixed,
    ) -> Result<(), SweepError> {
        if p.method != Method::Continuum {
            return Ok(());
        }
        let ignored = |s: &Settings| {
            s.origins
                .iter()
                .filter(|(name, _)| Param::named(name).is_some_and(|q| !q.spec.continuum))
                .min_by_key(|(_, o)| o.span.start)
                .map(|(name, o)| (*name, o.clone(), s.auto_nodes()))
        };
        if let Some((name, o, auto)) = ignored(block).or_else(|| ignored(&fixed.settings)) {
            let why = if name == "nodes" && auto {
                " (nodes = \"auto\" sizes a mesh for this very continuum mode)"
            } else {
                ""
            };
            return Err(self.err(
                &o.key,
                Some(&o.span),
                format!("`{name}` {}{why}, for {}", continuum_refuses(), describe(p)),
            ));
        }
        if fixed.replicas > 1 || fixed.seed != SampleParams::default().seed {
            return Err(self.err(
                "fixed",
                None,
                "`seed` and `replicas` do not apply to method \"continuum\": the strip's onset has no random choice, so every replica would be the same job; leave them out",
            ));
        }
        Ok(())
    }

    /// Choose the node count of a `nodes = "auto"` job (and refuse a
    /// `target_error` that sizes nothing).
    fn resolve_nodes(
        &self,
        p: &mut SampleParams,
        auto: bool,
        (block, fixed, fixed_auto): (&Settings, &Settings, bool),
        sizing: &mut AutoSizing,
    ) -> Result<(), SweepError> {
        let origin = |name: &str| {
            block
                .origins
                .get(name)
                .or_else(|| fixed.origins.get(name))
                .map(|o| (o.key.clone(), Some(o.span.clone())))
                .unwrap_or((format!("fixed.{name}"), None))
        };
        if !auto {
            if p.target_error.is_none() {
                return Ok(());
            }
            // A [fixed] target meant for automatic meshes does not apply to
            // a block that gives its node count; anywhere else it is a mistake.
            if !block.has("target_error") && fixed_auto {
                p.target_error = None;
                return Ok(());
            }
            let (key, span) = origin("target_error");
            return Err(self.err(
                &key,
                span.as_ref(),
                "target_error sizes automatic meshes only: set nodes = \"auto\" with it, or drop it",
            ));
        }
        let target = p.target_error.unwrap_or(resolution::DEFAULT_TARGET_ERROR);
        p.target_error = Some(target);
        let (key, span) = origin("nodes");
        p.nodes = sizing
            .nodes(p, target)
            .map_err(|e| self.err(&key, span.as_ref(), format!("{e}, for {}", describe(p))))?;
        Ok(())
    }

    /// Whole-job checks: `SampleParams::validate` and cross-field rules, with
    /// the error placed on the key that set the offending value.
    fn check_job(
        &self,
        p: &SampleParams,
        overrides: &Settings,
        fixed: &Settings,
        axis_origins: [&Origin; 3],
    ) -> Result<(), SweepError> {
        let place = |name: &str| -> (String, Option<Range<usize>>) {
            if let Some(i) = axes().iter().position(|a| a.name == name) {
                let o = axis_origins[i];
                return (o.key.clone(), Some(o.span.clone()));
            }
            if let Some(o) = overrides.origins.get(name) {
                return (o.key.clone(), Some(o.span.clone()));
            }
            if let Some(o) = fixed.origins.get(name) {
                return (o.key.clone(), Some(o.span.clone()));
            }
            (format!("fixed.{name}"), None)
        };
        let located = |e: ParamError| {
            let (key, span) = place(e.name);
            let default = if span.is_none() { " (the default)" } else { "" };
            self.err(
                &key,
                span.as_ref(),
                format!("{}{default}, for {}", e.message, describe(p)),
            )
        };
        p.validate().map_err(located)?;
        if let Some(&a) = p.stress_alphas.iter().find(|&&a| a > p.alpha_max) {
            let (key, span) = place("stress_alphas");
            return Err(self.err(
                &key,
                span.as_ref(),
                format!(
                    "expected confinements up to alpha_max = {}, got {a}: the twist protocol never reaches it",
                    p.alpha_max
                ),
            ));
        }
        Ok(())
    }
}
