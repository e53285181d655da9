//! Sweep files: the model, validation, expansion into jobs, canonical job id.
//!
//! A sweep file (TOML, documented in `SWEEPS.md`) names a campaign, sets the
//! fixed physics and numerics, and spans `h_over_w`, `width` and `tension`
//! with a `[grid]` (a cartesian product) and/or `[[ribbon]]` blocks (one
//! ribbon each, with its own tension axis and overrides). [`load`] reads,
//! checks and expands it into [`Job`]s, each a [`SampleParams`] and its
//! canonical [`id::job_id`]. Every problem is a [`SweepError`] naming the file,
//! the dotted key, the line and column, and what was expected.

pub mod error;
pub mod id;
mod settings;

use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};
use toml::Spanned;

pub use error::SweepError;
pub use id::{job_id, params_json};

use crate::experiment::params::{Param, ParamError, Value};
use crate::experiment::resolution;
use crate::experiment::SampleParams;
use settings::{array_valued, axes, is_axis, Settings};

/// Largest number of jobs one sweep may expand to.
pub const MAX_JOBS: usize = 100_000;
/// Largest number of replicas (seeds) per point.
pub const MAX_REPLICAS: u64 = 10_000;

/// One job of a sweep: its parameters and canonical id.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Canonical job id ([`id::job_id`] of `params`).
    pub id: String,
    /// The job's parameters.
    pub params: SampleParams,
}

/// A checked, expanded sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Where it was read from.
    pub path: PathBuf,
    /// The campaign name (`campaign = "..."`).
    pub campaign: String,
    /// Optional free text (`description = "..."`).
    pub description: Option<String>,
    /// The file's text as read.
    pub source: String,
    /// The jobs, in file order: `[grid]` first (last axis fastest: `h_over_w`,
    /// then `width`, then `tension`, then list-valued settings in file
    /// order, then replicas), then each `[[ribbon]]`.
    pub jobs: Vec<Job>,
}

/// Read, check and expand a sweep file.
pub fn load(path: &Path) -> Result<Sweep, SweepError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SweepError::new(path, None, format!("cannot read the sweep file: {e}")))?;
    parse(path, &text)
}

/// Check and expand the text of a sweep file; `path` is used in errors.
pub fn parse(path: &Path, text: &str) -> Result<Sweep, SweepError> {
    Parser { file: path, text }.sweep()
}

type Node<'i> = Spanned<DeValue<'i>>;

const TOP_KEYS: &[&str] = &["campaign", "description", "fixed", "grid", "ribbon"];
/// Where a value was set: its dotted key and byte span.
#[derive(Debug, Clone)]
struct Origin {
    key: String,
    span: Range<usize>,
}

/// One axis value and where it came from.
#[derive(Debug, Clone)]
struct Point {
    value: f64,
    origin: Origin,
}

impl Point {
    fn at(value: f64, key: String, span: Range<usize>) -> Point {
        Point {
            value,
            origin: Origin { key, span },
        }
    }
}

/// The top-level keys of a sweep file, as given.
#[derive(Default)]
struct TopLevel<'n, 'i> {
    campaign: Option<&'n Node<'i>>,
    description: Option<String>,
    fixed: Option<&'n Node<'i>>,
    grid: Option<&'n Node<'i>>,
    ribbons: Option<&'n Node<'i>>,
}

/// `[fixed]`: its settings, the seeds, and the parameters every job
/// starts from (the defaults with the settings applied).
struct Fixed {
    settings: Settings,
    /// The first replica's seed.
    seed: u64,
    replicas: u64,
    base: SampleParams,
    /// Whether the settings ask for `nodes = "auto"`.
    auto: bool,
}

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

/// A `[grid]` or one `[[ribbon]]`: three axes and overrides.
struct Block<'n, 'i> {
    name: String,
    span: Range<usize>,
    axes: [Vec<Point>; 3],
    /// The single-valued overrides.
    overrides: Settings,
    /// The list-valued keys in file order, each value already checked on
    /// its own: every combination of their values is one variant of the
    /// block. They are combined only once the block's job count is known
    /// to be within [`MAX_JOBS`], so a product of many lists is refused
    /// without being built.
    lists: Vec<ListKey<'n, 'i>>,
}

/// A key of a block written as a list of values.
struct ListKey<'n, 'i> {
    key: String,
    /// Where the list is written (lists combine in file order).
    span: Range<usize>,
    name: &'n str,
    k: &'n Spanned<toml::de::DeString<'i>>,
    items: &'n [Node<'i>],
}

impl Block<'_, '_> {
    /// How many jobs the block expands to (saturating), and the keys that
    /// multiply it (`h_over_w 2 x nodes 10 x replicas 3`).
    fn count(&self, replicas: u64) -> (u128, String) {
        let mut factors: Vec<(&str, usize)> = axes()
            .iter()
            .zip(&self.axes)
            .map(|(a, points)| (a.name, points.len()))
            .collect();
        factors.extend(self.lists.iter().map(|l| (l.name, l.items.len())));
        factors.push(("replicas", replicas as usize));
        let n = factors
            .iter()
            .fold(1u128, |n, (_, f)| n.saturating_mul(*f as u128));
        let shown: Vec<String> = factors
            .iter()
            .filter(|(_, f)| *f > 1)
            .map(|(k, f)| format!("{k} {f}"))
            .collect();
        (n, shown.join(" x "))
    }
}

struct Parser<'a> {
    file: &'a Path,
    text: &'a str,
}

fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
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

/// What makes two values of a list the same: the text of a string or a
/// boolean, the value of a number (`3000` and `3000.0` are the same).
fn value_key(v: &Node<'_>) -> String {
    match v.get_ref() {
        DeValue::String(x) => format!("s{x}"),
        DeValue::Boolean(x) => format!("b{x}"),
        x => match as_number(x) {
            Some(n) => format!("n{}", (n + 0.0).to_bits()),
            None => format!("@{}", v.span().start),
        },
    }
}

fn as_number(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .ok()
            .map(|i| i as f64),
        DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
        _ => None,
    }
}

fn describe(p: &SampleParams) -> String {
    format!(
        "h_over_w = {}, width = {}, tension = {}, seed = {}",
        p.h_over_w, p.width, p.tension, p.seed
    )
}

impl<'a> Parser<'a> {
    fn err(&self, key: &str, span: Option<&Range<usize>>, msg: impl Into<String>) -> SweepError {
        let key = if key.is_empty() {
            None
        } else {
            Some(key.to_string())
        };
        SweepError::new(self.file, key, msg).at(self.text, span.map(|s| s.start))
    }

    fn table<'n, 'i>(&self, key: &str, v: &'n Node<'i>) -> Result<&'n DeTable<'i>, SweepError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(t),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!("expected a table, got {}", type_name(other)),
            )),
        }
    }

    fn string(&self, key: &str, v: &Node<'_>) -> Result<String, SweepError> {
        match v.get_ref() {
            DeValue::String(s) => Ok(s.to_string()),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!("expected a string, got {}", type_name(other)),
            )),
        }
    }

    fn boolean(&self, key: &str, v: &Node<'_>) -> Result<bool, SweepError> {
        match v.get_ref() {
            DeValue::Boolean(b) => Ok(*b),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!("expected true or false, got {}", type_name(other)),
            )),
        }
    }

    fn integer(&self, key: &str, v: &Node<'_>, what: &str) -> Result<i64, SweepError> {
        match v.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix()).map_err(|_| {
                self.err(
                    key,
                    Some(&v.span()),
                    format!("expected {what}, got an integer out of range"),
                )
            }),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!("expected {what}, got {}", type_name(other)),
            )),
        }
    }

    /// A finite number (integer or float).
    fn number(&self, key: &str, v: &Node<'_>, what: &str) -> Result<f64, SweepError> {
        let x = match v.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .map(|i| i as f64)
                .unwrap_or(f64::NAN),
            DeValue::Float(f) => f.as_str().parse::<f64>().unwrap_or(f64::NAN),
            other => {
                return Err(self.err(
                    key,
                    Some(&v.span()),
                    format!("expected {what}, got {}", type_name(other)),
                ))
            }
        };
        if !x.is_finite() {
            return Err(self.err(key, Some(&v.span()), format!("expected {what}, got {x}")));
        }
        Ok(x)
    }

    fn array<'n, 'i>(&self, key: &str, v: &'n Node<'i>) -> Result<&'n [Node<'i>], SweepError> {
        match v.get_ref() {
            DeValue::Array(a) => Ok(a),
            other => Err(self.err(
                key,
                Some(&v.span()),
                format!("expected an array, got {}", type_name(other)),
            )),
        }
    }

    fn sweep(&self) -> Result<Sweep, SweepError> {
        let doc = DeTable::parse(self.text).map_err(|e| {
            let msg = e.message().trim().to_string();
            self.err("", e.span().as_ref(), format!("invalid TOML: {msg}"))
        })?;
        let top = self.top_level(doc.get_ref())?;
        let campaign = self.campaign(top.campaign)?;
        let fixed = self.fixed(top.fixed)?;
        let blocks = self.blocks(top.grid, top.ribbons)?;
        let total = self.job_count(&blocks, fixed.replicas)?;
        let jobs = self.expand(&blocks, &fixed, total)?;
        Ok(Sweep {
            path: self.file.to_path_buf(),
            campaign,
            description: top.description,
            source: self.text.to_string(),
            jobs,
        })
    }

    /// The top-level keys, each where it is; `description` checked at once
    /// (in file order with the unknown keys).
    fn top_level<'n, 'i>(&self, doc: &'n DeTable<'i>) -> Result<TopLevel<'n, 'i>, SweepError> {
        let mut top = TopLevel::default();
        for (k, v) in doc.iter() {
            let name = k.get_ref().as_ref();
            match name {
                "campaign" => top.campaign = Some(v),
                "description" => top.description = Some(self.string("description", v)?),
                "fixed" => top.fixed = Some(v),
                "grid" => top.grid = Some(v),
                "ribbon" => top.ribbons = Some(v),
                _ => {
                    return Err(self.err(
                        name,
                        Some(&k.span()),
                        format!("unknown key; expected one of {}", TOP_KEYS.join(", ")),
                    ))
                }
            }
        }
        Ok(top)
    }

    /// The campaign name, which a sweep must give.
    fn campaign(&self, v: Option<&Node<'_>>) -> Result<String, SweepError> {
        match v {
            None => Err(self.err(
                "campaign",
                None,
                "missing; expected a campaign name, e.g. `campaign = \"demo\"`",
            )),
            Some(v) => self.campaign_name(v),
        }
    }

    /// `[fixed]` (absent: no settings, one replica of the default seed),
    /// and the parameters every job starts from.
    fn fixed(&self, v: Option<&Node<'_>>) -> Result<Fixed, SweepError> {
        let mut fixed = Fixed {
            settings: Settings::default(),
            seed: SampleParams::default().seed,
            replicas: 1,
            base: SampleParams::default(),
            auto: false,
        };
        let mut seed_origin = None;
        if let Some(v) = v {
            let t = self.table("fixed", v)?;
            for (k, v) in t.iter() {
                let name = k.get_ref().as_ref();
                let key = format!("fixed.{name}");
                match name {
                    "seed" => {
                        fixed.seed = self.seed(&key, v)?;
                        seed_origin = Some(Origin {
                            key: key.clone(),
                            span: v.span(),
                        });
                    }
                    "replicas" => fixed.replicas = self.replicas(&key, v)?,
                    _ if is_axis(name) => {
                        return Err(self.err(
                            &key,
                            Some(&k.span()),
                            format!(
                                "`{name}` is an axis: set it in [grid] or in each [[ribbon]], not in [fixed]"
                            ),
                        ))
                    }
                    _ => self.setting(&mut fixed.settings, &key, name, k, v, true)?,
                }
            }
        }
        self.check_seeds(&fixed, seed_origin.as_ref())?;
        fixed.settings.apply(&mut fixed.base, &mut fixed.auto);
        fixed.base.seed = fixed.seed;
        Ok(fixed)
    }

    /// `fixed.seed`: a non-negative integer.
    fn seed(&self, key: &str, v: &Node<'_>) -> Result<u64, SweepError> {
        let s = self.integer(key, v, "a non-negative integer")?;
        if s < 0 {
            return Err(self.err(
                key,
                Some(&v.span()),
                format!("expected a non-negative integer, got {s}"),
            ));
        }
        Ok(s as u64)
    }

    /// `fixed.replicas`: an integer in `1..=MAX_REPLICAS`.
    fn replicas(&self, key: &str, v: &Node<'_>) -> Result<u64, SweepError> {
        let r = self.integer(key, v, &format!("an integer in 1..={MAX_REPLICAS}"))?;
        if r < 1 || r as u64 > MAX_REPLICAS {
            return Err(self.err(
                key,
                Some(&v.span()),
                format!("expected an integer in 1..={MAX_REPLICAS}, got {r}"),
            ));
        }
        Ok(r as u64)
    }

    /// The replicas' seeds `seed .. seed + replicas` fit the store's
    /// signed 64-bit integers.
    fn check_seeds(&self, fixed: &Fixed, origin: Option<&Origin>) -> Result<(), SweepError> {
        let (seed, replicas) = (fixed.seed, fixed.replicas);
        if seed
            .checked_add(replicas - 1)
            .is_none_or(|last| last > i64::MAX as u64)
        {
            return Err(self.err(
                origin.map_or("fixed.seed", |o| o.key.as_str()),
                origin.map(|o| &o.span),
                format!(
                    "expected seeds that fit in a signed 64-bit integer, got seed {seed} with {replicas} replicas"
                ),
            ));
        }
        Ok(())
    }

    /// The `[grid]` and the `[[ribbon]]` blocks, in that order; at least one.
    fn blocks<'n, 'i>(
        &self,
        grid: Option<&'n Node<'i>>,
        ribbons: Option<&'n Node<'i>>,
    ) -> Result<Vec<Block<'n, 'i>>, SweepError> {
        let mut blocks = Vec::new();
        if let Some(v) = grid {
            let t = self.table("grid", v)?;
            blocks.push(self.block("grid".to_string(), v.span(), t)?);
        }
        if let Some(v) = ribbons {
            for (i, item) in self.ribbon_items(v)?.iter().enumerate() {
                let name = format!("ribbon[{i}]");
                let t = self.table(&name, item)?;
                blocks.push(self.block(name, item.span(), t)?);
            }
        }
        if blocks.is_empty() {
            return Err(self.err(
                "grid",
                None,
                "missing; expected a [grid] table or at least one [[ribbon]] table",
            ));
        }
        Ok(blocks)
    }

    /// `ribbon`: a non-empty array (of tables, checked one by one).
    fn ribbon_items<'n, 'i>(&self, v: &'n Node<'i>) -> Result<&'n [Node<'i>], SweepError> {
        let items = match v.get_ref() {
            DeValue::Array(a) => a,
            other => {
                return Err(self.err(
                    "ribbon",
                    Some(&v.span()),
                    format!(
                        "expected an array of tables ([[ribbon]] sections), got {}",
                        type_name(other)
                    ),
                ))
            }
        };
        if items.is_empty() {
            return Err(self.err(
                "ribbon",
                Some(&v.span()),
                "expected at least one [[ribbon]] table, got an empty array",
            ));
        }
        Ok(items)
    }

    /// The number of jobs the blocks expand to, counted before expanding:
    /// a product of many axes and lists is refused at once, without
    /// building any of it (the error names the largest block).
    fn job_count(&self, blocks: &[Block<'_, '_>], replicas: u64) -> Result<usize, SweepError> {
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
    fn expand(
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

    fn campaign_name(&self, v: &Node<'_>) -> Result<String, SweepError> {
        let s = self.string("campaign", v)?;
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !ok {
            return Err(self.err(
                "campaign",
                Some(&v.span()),
                format!("expected a name of 1 to 64 characters from A-Z a-z 0-9 _ - ., got {s:?}"),
            ));
        }
        Ok(s)
    }

    fn block<'n, 'i>(
        &self,
        name: String,
        span: Range<usize>,
        t: &'n DeTable<'i>,
    ) -> Result<Block<'n, 'i>, SweepError> {
        let mut given: [Option<Vec<Point>>; 3] = [None, None, None];
        let mut overrides = Settings::default();
        let mut lists = Vec::new();
        for (k, v) in t.iter() {
            let kname = k.get_ref().as_ref();
            let key = format!("{name}.{kname}");
            match axes().iter().position(|a| a.name == kname) {
                Some(i) => {
                    let points = self.axis(&key, axes()[i], v)?;
                    let mut seen = HashSet::with_capacity(points.len());
                    for pt in &points {
                        if !seen.insert(pt.value.to_bits()) {
                            return Err(self.err(
                                &pt.origin.key,
                                Some(&pt.origin.span),
                                format!(
                                    "duplicate point: {} appears twice; expected distinct values",
                                    pt.value
                                ),
                            ));
                        }
                    }
                    given[i] = Some(points);
                }
                None => match v.get_ref() {
                    DeValue::Array(items) if !array_valued(kname) => lists.push(ListKey {
                        key,
                        span: v.span(),
                        name: kname,
                        k,
                        items,
                    }),
                    _ => self.setting(&mut overrides, &key, kname, k, v, false)?,
                },
            }
        }
        // Each list-valued key is one more axis of the block; its values
        // are checked here one by one, and combined in `variants`.
        lists.sort_by_key(|l| l.span.start);
        for l in &lists {
            if l.items.is_empty() {
                return Err(self.err(
                    &l.key,
                    Some(&l.span),
                    "expected a non-empty list of values, got an empty one",
                ));
            }
            let mut seen = HashSet::with_capacity(l.items.len());
            for (i, item) in l.items.iter().enumerate() {
                let ik = format!("{}[{i}]", l.key);
                if !seen.insert(value_key(item)) {
                    return Err(self.err(
                        &ik,
                        Some(&item.span()),
                        "duplicate value: it appears earlier in the list; expected distinct values",
                    ));
                }
                self.setting(&mut Settings::default(), &ik, l.name, l.k, item, false)?;
            }
        }
        let mut out: [Vec<Point>; 3] = Default::default();
        for (i, a) in given.into_iter().enumerate() {
            match a {
                Some(a) => out[i] = a,
                None => {
                    return Err(self.err(
                        &format!("{name}.{}", axes()[i].name),
                        Some(&span),
                        format!(
                            "missing; expected `{}` in `{name}` (a number, a list, or {{ values | linspace | logspace = ... }})",
                            axes()[i].name
                        ),
                    ))
                }
            }
        }
        Ok(Block {
            name,
            span,
            axes: out,
            overrides,
            lists,
        })
    }

    /// Every combination of a block's list values over its overrides, the
    /// lists in file order (the last one fastest); a single entry when it
    /// has none. Called once the block's size is known to be bounded.
    fn variants(&self, b: &Block<'_, '_>) -> Result<Vec<Settings>, SweepError> {
        let mut variants = vec![b.overrides.clone()];
        for l in &b.lists {
            let mut next = Vec::with_capacity(variants.len() * l.items.len());
            for base in &variants {
                for (i, item) in l.items.iter().enumerate() {
                    let mut s = base.clone();
                    self.setting(&mut s, &format!("{}[{i}]", l.key), l.name, l.k, item, false)?;
                    next.push(s);
                }
            }
            variants = next;
        }
        Ok(variants)
    }

    /// An axis of a block: one number, a list, or a one-key table
    /// (`values`, `linspace`, `logspace`).
    fn axis(&self, key: &str, axis: &Param, v: &Node<'_>) -> Result<Vec<Point>, SweepError> {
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

#[cfg(test)]
mod tests;
