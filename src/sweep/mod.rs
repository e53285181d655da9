//! Sweep files: the model, validation, expansion into jobs, canonical job id.
//!
//! A sweep file (TOML, documented in `SWEEPS.md`) names a campaign, sets the
//! fixed physics and numerics, and spans `h_over_w`, `width` and `tension`
//! with a `[grid]` (a cartesian product) and/or `[[ribbon]]` blocks (one
//! ribbon each, with its own tension axis and overrides). [`load`] reads,
//! checks and expands it into [`Job`]s, each a [`SampleParams`] and its
//! canonical [`id::job_id`]. Every problem is a [`SweepError`] naming the file,
//! the dotted key, the line and column, and what was expected.

mod axis;
pub mod error;
mod expand;
pub mod id;
mod settings;

use std::collections::HashSet;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};
use toml::Spanned;

pub use error::SweepError;
pub use id::{job_id, params_json};

use crate::experiment::params::Param;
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

    /// A `[grid]` or `[[ribbon]]` table. Checked in this order: its keys
    /// in file order (an axis's points, distinct; a single-valued
    /// override), then its list-valued keys in file order (each value on
    /// its own), then that it gives all three axes.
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
                Some(i) => given[i] = Some(self.distinct_points(&key, axes()[i], v)?),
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
            self.check_list(l)?;
        }
        let axes = self.required_axes(&name, &span, given)?;
        Ok(Block {
            name,
            span,
            axes,
            overrides,
            lists,
        })
    }

    /// The points of an axis, none twice.
    fn distinct_points(
        &self,
        key: &str,
        axis: &Param,
        v: &Node<'_>,
    ) -> Result<Vec<Point>, SweepError> {
        let points = self.axis(key, axis, v)?;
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
        Ok(points)
    }

    /// A list-valued key: not empty, no value twice, each value a valid
    /// setting on its own.
    fn check_list(&self, l: &ListKey<'_, '_>) -> Result<(), SweepError> {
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
        Ok(())
    }

    /// The three axes of block `name`, each of which it must give.
    fn required_axes(
        &self,
        name: &str,
        span: &Range<usize>,
        given: [Option<Vec<Point>>; 3],
    ) -> Result<[Vec<Point>; 3], SweepError> {
        let mut out: [Vec<Point>; 3] = Default::default();
        for (i, a) in given.into_iter().enumerate() {
            match a {
                Some(a) => out[i] = a,
                None => {
                    return Err(self.err(
                        &format!("{name}.{}", axes()[i].name),
                        Some(span),
                        format!(
                            "missing; expected `{}` in `{name}` (a number, a list, or {{ values | linspace | logspace = ... }})",
                            axes()[i].name
                        ),
                    ))
                }
            }
        }
        Ok(out)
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
}

#[cfg(test)]
mod tests;
