//! The onset lag of a group behind the reference, sample by sample:
//! `alpha_c(group) / alpha_c(reference) - 1` for the same ribbon and
//! tension, what the lag figure draws against `1/eps`.

use std::collections::HashMap;

use serde::Serialize;

use crate::report::scaling::scan::partition;
use crate::report::SampleRecord;

/// One sample of a group beside the reference's at its ribbon and tension.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LagRow {
    pub job_id: String,
    pub h_over_w: f64,
    pub width: f64,
    pub length: f64,
    pub tension: f64,
    pub inv_eps: f64,
    /// The group's onset.
    pub alpha_c: f64,
    /// The reference's: the mean over its samples at this ribbon and
    /// tension (several where a campaign also varies the mesh).
    pub reference_alpha_c: f64,
    /// How many reference samples the mean is over.
    pub reference_samples: usize,
    /// `alpha_c / reference_alpha_c - 1`.
    pub lag: f64,
}

impl LagRow {
    /// Its ribbon and tension ([`crate::report::scaling::match_key`]).
    pub fn match_key(&self) -> [String; 4] {
        crate::report::scaling::match_key(self.h_over_w, self.width, self.length, self.tension)
    }
}

/// The lag of every longitudinal sample of `group` with an onset against
/// the longitudinal reference samples with one at the same ribbon and
/// tension ([`SampleRecord::match_key`]), by `1/eps`. Samples without a
/// match are left out.
pub fn lag_rows(reference: &[SampleRecord], group: &[SampleRecord]) -> Vec<LagRow> {
    let mut by_key: HashMap<[String; 4], (f64, usize)> = HashMap::new();
    for s in partition(reference).0 {
        if let Some(a) = s.alpha_c.filter(|a| a.is_finite()) {
            let e = by_key.entry(s.match_key()).or_insert((0.0, 0));
            e.0 += a;
            e.1 += 1;
        }
    }
    let mut rows: Vec<LagRow> = partition(group)
        .0
        .into_iter()
        .filter_map(|s| {
            let alpha_c = s.alpha_c.filter(|a| a.is_finite())?;
            let &(sum, n) = by_key.get(&s.match_key())?;
            let reference_alpha_c = sum / n as f64;
            Some(LagRow {
                job_id: s.job_id.clone(),
                h_over_w: s.h_over_w,
                width: s.width,
                length: s.length,
                tension: s.tension,
                inv_eps: s.inv_eps,
                alpha_c,
                reference_alpha_c,
                reference_samples: n,
                lag: alpha_c / reference_alpha_c - 1.0,
            })
        })
        .collect();
    rows.sort_by(|x, y| x.inv_eps.total_cmp(&y.inv_eps));
    rows
}
