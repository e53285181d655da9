//! A campaign's samples grouped by how their onset was seen, and which
//! group the main fits of `ribbon report` use.

use std::borrow::Cow;

use serde::Serialize;

use super::Protocol;
use crate::experiment::params::Method;
use crate::report::SampleRecord;

/// Which onset of a group's samples is their `alpha_c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The stability onset (quasi-static and continuum samples).
    Stability,
    /// The amplitude onset (dynamic samples, and the quasi-static samples'
    /// `alpha_c_amplitude`).
    Amplitude,
}

impl Criterion {
    /// The word in the tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Criterion::Stability => "stability",
            Criterion::Amplitude => "amplitude",
        }
    }
}

/// The samples of one onset definition, `alpha_c` being that onset.
#[derive(Debug, Clone)]
pub struct Group {
    /// `quasi-static`, `quasi-static, amplitude`, `continuum`, or a dynamic
    /// protocol's label (see [`Protocol::label`]).
    pub label: String,
    pub protocol: Protocol,
    pub criterion: Criterion,
    pub samples: Vec<SampleRecord>,
}

/// The distinct protocols of `samples`, in [`Protocol::order`].
pub fn protocols(samples: &[SampleRecord]) -> Vec<Protocol> {
    let mut out: Vec<Protocol> = Vec::new();
    for s in samples {
        if !out.contains(&s.protocol) {
            out.push(s.protocol);
        }
    }
    out.sort_by(Protocol::order);
    out
}

/// The protocol the main fits use: the only one; with several, the
/// quasi-static samples when there are any, else the first protocol in
/// [`Protocol::order`] (continuum, then the slowest dynamic rate).
/// `None` for no samples.
pub fn main_protocol(samples: &[SampleRecord]) -> Option<Protocol> {
    let all = protocols(samples);
    let qs = Protocol::of(Method::Quasistatic, None, None, None);
    all.iter().find(|&&p| p == qs).or(all.first()).copied()
}

/// The samples the main fits use (see [`main_protocol`]): all of them when
/// the campaign has one protocol, so such a report is what it always was.
pub fn main_samples(samples: &[SampleRecord]) -> Cow<'_, [SampleRecord]> {
    if protocols(samples).len() <= 1 {
        return Cow::Borrowed(samples);
    }
    let main = main_protocol(samples);
    Cow::Owned(
        samples
            .iter()
            .filter(|s| Some(s.protocol) == main)
            .cloned()
            .collect(),
    )
}

/// Every onset definition of `samples`: one group per protocol (stability
/// onset for quasi-static and continuum samples, amplitude onset for
/// dynamic ones), and after the quasi-static group the same samples by
/// their amplitude onset (those that have one), labelled
/// `quasi-static, amplitude`.
pub fn groups(samples: &[SampleRecord]) -> Vec<Group> {
    let mut out = Vec::new();
    for p in protocols(samples) {
        let of: Vec<SampleRecord> = samples
            .iter()
            .filter(|s| s.protocol == p)
            .cloned()
            .collect();
        let amplitude = (p.method == Method::Quasistatic).then(|| amplitude_samples(&of));
        out.push(Group {
            label: p.label(),
            protocol: p,
            criterion: if p.is_dynamic() {
                Criterion::Amplitude
            } else {
                Criterion::Stability
            },
            samples: of,
        });
        if let Some(a) = amplitude.filter(|a| !a.is_empty()) {
            out.push(Group {
                label: format!("{}, amplitude", p.label()),
                protocol: p,
                criterion: Criterion::Amplitude,
                samples: a,
            });
        }
    }
    out
}

/// The quasi-static samples with an amplitude onset, that onset as their
/// `alpha_c`.
fn amplitude_samples(qs: &[SampleRecord]) -> Vec<SampleRecord> {
    qs.iter()
        .filter_map(|s| {
            Some(SampleRecord {
                alpha_c: Some(s.alpha_c_amplitude?),
                ..s.clone()
            })
        })
        .collect()
}
