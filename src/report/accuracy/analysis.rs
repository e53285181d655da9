//! The accuracy study over the jobs: samples and variants, each job's
//! values and errors against its sample's reference, and the fronts.

use serde::Serialize;

use super::{
    candidate, choose_reference, pareto_front, target_error, Candidate, JobRecord, Reference,
    SampleKey, StudyQuantity, VariantKey, MIN_SERIES_POINTS, ORDER_RANGE, PARETO_RULE,
    QUANTITY_RULE, REFERENCE_RULE, SAFETY_FACTOR, SCHEMA,
};
use crate::lsa::{self, LsaSettings, StripSpec};
use crate::report::load::class_name;
use crate::report::plot::FigureFile;

/// Options of [`analyse`].
#[derive(Debug, Clone, Copy)]
pub struct AccuracyOptions {
    /// Compute the continuum check (`crate::lsa`, ~0.2 s per sample).
    pub continuum: bool,
}

impl Default for AccuracyOptions {
    fn default() -> Self {
        AccuracyOptions { continuum: true }
    }
}

/// One quantity of one job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobValue {
    pub value: Option<f64>,
    /// The `results` column it came from.
    pub source: Option<&'static str>,
    /// `|f - f_ref| / |f_ref|`.
    pub rel_error: Option<f64>,
    pub on_front: bool,
}

/// One job of a sample, as the tables show it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobEntry {
    pub job_id: String,
    pub state: String,
    /// `jobs.failure_class` of a failed job (`other`: not the method's).
    pub failure_class: Option<String>,
    pub last_error: Option<String>,
    pub variant: String,
    /// Index into the sample's `variants`.
    pub variant_index: usize,
    pub target_error: Option<f64>,
    /// `nodes` asked for (the parameter).
    pub nodes_requested: Option<u64>,
    /// `nodes` reached (done jobs).
    pub nodes: Option<u64>,
    pub wall_s: Option<f64>,
    pub phase: Option<String>,
    pub alpha_c: JobValue,
    pub lambda: JobValue,
}

impl JobEntry {
    pub fn value(&self, q: StudyQuantity) -> &JobValue {
        match q {
            StudyQuantity::AlphaC => &self.alpha_c,
            StudyQuantity::Lambda => &self.lambda,
        }
    }

    fn value_mut(&mut self, q: StudyQuantity) -> &mut JobValue {
        match q {
            StudyQuantity::AlphaC => &mut self.alpha_c,
            StudyQuantity::Lambda => &mut self.lambda,
        }
    }
}

/// A variant of a sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantInfo {
    pub label: String,
    pub key: VariantKey,
    /// Colour and shape index (shared by the fixed and auto forms, and the
    /// same in every sample).
    pub style: usize,
    pub jobs: usize,
    pub done: usize,
    pub failed: usize,
}

/// The continuum onset of the sample's infinite strip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Continuum {
    pub alpha_c: Option<f64>,
    pub lambda_over_l: Option<f64>,
    pub phase: Option<String>,
    pub error: Option<String>,
}

/// One sample of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleStudy {
    pub label: String,
    pub key: SampleKey,
    pub inv_eps: f64,
    pub variants: Vec<VariantInfo>,
    /// `alpha_c`, then `lambda`.
    pub references: Vec<Reference>,
    pub continuum: Option<Continuum>,
    pub jobs: Vec<JobEntry>,
    /// The figure's file stem, once drawn.
    pub figure: Option<String>,
}

impl SampleStudy {
    pub fn reference(&self, q: StudyQuantity) -> &Reference {
        &self.references[q.index()]
    }
}

/// A job left out (its parameters could not be read).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub job_id: String,
    pub reason: String,
}

/// The rules the study applied.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rules {
    pub quantities: &'static str,
    pub reference: &'static str,
    pub pareto: &'static str,
    pub safety_factor: f64,
    pub order_range: (f64, f64),
    pub min_series_points: usize,
}

/// The whole study (`accuracy.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyStudy {
    pub schema: &'static str,
    pub rules: Rules,
    pub n_jobs: usize,
    pub n_done: usize,
    pub n_failed: usize,
    /// Queued or running.
    pub n_pending: usize,
    pub samples: Vec<SampleStudy>,
    pub skipped: Vec<Skipped>,
    /// Every figure written (filled by [`write_study`]).
    pub figures: Vec<FigureFile>,
}

/// Group, choose the references, compute the errors and the fronts.
pub fn analyse(jobs: &[JobRecord], opts: &AccuracyOptions) -> AccuracyStudy {
    let mut skipped = Vec::new();
    // (key, jobs with their variant), in order of the samples' first job
    let mut groups: Vec<(SampleKey, Vec<(&JobRecord, VariantKey)>)> = Vec::new();
    for j in jobs {
        let key = match SampleKey::from_params(&j.params) {
            Ok(k) => k,
            Err(reason) => {
                skipped.push(Skipped {
                    job_id: j.job_id.clone(),
                    reason,
                });
                continue;
            }
        };
        let v = VariantKey::from_params(&j.params);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push((j, v)),
            None => groups.push((key, vec![(j, v)])),
        }
    }
    // one style per fixed variant, over all samples
    let mut styles: Vec<VariantKey> = groups
        .iter()
        .flat_map(|g| g.1.iter().map(|(_, v)| v.fixed()))
        .collect();
    styles.sort_by_key(VariantKey::order_key);
    styles.dedup();
    let full_labels = groups.iter().any(|g| {
        let k = &groups[0].0;
        (g.0.width, g.0.length, g.0.youngs_modulus, g.0.poisson)
            != (k.width, k.length, k.youngs_modulus, k.poisson)
    });
    let samples = groups
        .into_iter()
        .map(|(key, members)| sample_study(key, &members, &styles, full_labels, opts))
        .collect();
    let count = |s: &str| jobs.iter().filter(|j| j.state == s).count();
    AccuracyStudy {
        schema: SCHEMA,
        rules: Rules {
            quantities: QUANTITY_RULE,
            reference: REFERENCE_RULE,
            pareto: PARETO_RULE,
            safety_factor: SAFETY_FACTOR,
            order_range: ORDER_RANGE,
            min_series_points: MIN_SERIES_POINTS,
        },
        n_jobs: jobs.len(),
        n_done: count("done"),
        n_failed: count("failed"),
        n_pending: count("queued") + count("running"),
        samples,
        skipped,
        figures: Vec::new(),
    }
}

fn sample_study(
    key: SampleKey,
    members: &[(&JobRecord, VariantKey)],
    styles: &[VariantKey],
    full_labels: bool,
    opts: &AccuracyOptions,
) -> SampleStudy {
    let mut keys: Vec<VariantKey> = members.iter().map(|m| m.1.clone()).collect();
    keys.sort_by_key(VariantKey::order_key);
    keys.dedup();
    let variants: Vec<VariantInfo> = keys
        .iter()
        .map(|k| {
            let of = members.iter().filter(|m| &m.1 == k);
            VariantInfo {
                label: k.label(),
                key: k.clone(),
                style: styles.iter().position(|s| *s == k.fixed()).unwrap_or(0),
                jobs: of.clone().count(),
                done: of.clone().filter(|m| m.0.state == "done").count(),
                failed: of.filter(|m| m.0.state == "failed").count(),
            }
        })
        .collect();
    let mut entries: Vec<JobEntry> = members
        .iter()
        .map(|(j, v)| {
            let vi = keys.iter().position(|k| k == v).expect("variant listed");
            job_entry(j, v, vi, &variants[vi].label)
        })
        .collect();
    let continuum = opts.continuum.then(|| continuum_onset(&key));
    let references = StudyQuantity::ALL
        .iter()
        .map(|&q| reference_of(q, &keys, &mut entries, continuum.as_ref()))
        .collect();
    SampleStudy {
        label: key.label(full_labels),
        inv_eps: key.inv_eps(),
        key,
        variants,
        references,
        continuum,
        jobs: entries,
        figure: None,
    }
}

/// One job of a sample, with its values (errors come with the reference).
fn job_entry(j: &JobRecord, v: &VariantKey, vi: usize, label: &str) -> JobEntry {
    let qv = |q: StudyQuantity| {
        let val = j
            .result
            .as_ref()
            .filter(|_| j.state == "done")
            .and_then(|r| q.value(v.is_quasistatic(), r));
        JobValue {
            value: val.map(|x| x.0),
            source: val.map(|x| x.1),
            rel_error: None,
            on_front: false,
        }
    };
    JobEntry {
        job_id: j.job_id.clone(),
        state: j.state.clone(),
        failure_class: (j.state == "failed").then(|| class_name(j.failure_class).to_string()),
        last_error: j.last_error.clone(),
        variant: label.to_string(),
        variant_index: vi,
        target_error: target_error(&j.params),
        nodes_requested: j.params.get("nodes").and_then(serde_json::Value::as_u64),
        nodes: j.result.as_ref().map(|r| r.nodes),
        wall_s: j.result.as_ref().map(|r| r.wall_s),
        phase: j.result.as_ref().map(|r| r.phase.clone()),
        alpha_c: qv(StudyQuantity::AlphaC),
        lambda: qv(StudyQuantity::Lambda),
    }
}

/// The continuum onset of the sample's infinite strip (`crate::lsa`).
fn continuum_onset(key: &SampleKey) -> Continuum {
    let spec = StripSpec {
        h_over_w: key.h_over_w,
        tension: key.tension,
        poisson: key.poisson,
        aspect: key.length / key.width,
    };
    match lsa::onset(&spec, &LsaSettings::default()) {
        Ok(o) => Continuum {
            alpha_c: Some(o.alpha_c),
            lambda_over_l: Some(o.lambda_over_l),
            phase: Some(o.phase.to_string()),
            error: None,
        },
        Err(e) => Continuum {
            alpha_c: None,
            lambda_over_l: None,
            phase: None,
            error: Some(e.to_string()),
        },
    }
}

/// The reference of `q` among the sample's fixed-size quasi-static series,
/// with the continuum beside it; fills each job's error and front flag.
fn reference_of(
    q: StudyQuantity,
    keys: &[VariantKey],
    entries: &mut [JobEntry],
    continuum: Option<&Continuum>,
) -> Reference {
    let candidates: Vec<Candidate> = keys
        .iter()
        .enumerate()
        .filter(|(_, k)| k.is_quasistatic() && !k.auto)
        .filter_map(|(vi, k)| {
            let pts: Vec<(u64, f64)> = entries
                .iter()
                .filter(|e| e.variant_index == vi)
                .filter_map(|e| Some((e.nodes?, e.value(q).value?)))
                .collect();
            (!pts.is_empty()).then(|| candidate(&k.label(), &pts))
        })
        .collect();
    let mut r = choose_reference(q, candidates);
    r.continuum = continuum.and_then(|c| match q {
        StudyQuantity::AlphaC => c.alpha_c,
        StudyQuantity::Lambda => c.lambda_over_l,
    });
    if let (Some(c), Some(f)) = (r.continuum, r.value) {
        r.continuum_rel_diff = Some((c - f) / f.abs());
    }
    if let Some(f) = r.value {
        for e in entries.iter_mut() {
            let v = e.value_mut(q);
            v.rel_error = v.value.map(|x| (x - f).abs() / f.abs());
        }
        let pts: Vec<(usize, (f64, f64))> = entries
            .iter()
            .enumerate()
            .filter_map(|(i, e)| Some((i, (e.wall_s?, e.value(q).rel_error?))))
            .collect();
        let front = pareto_front(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
        for ((i, _), on) in pts.iter().zip(front) {
            entries[*i].value_mut(q).on_front = on;
        }
    }
    r
}
