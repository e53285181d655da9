//! The samples of the figures grouped for drawing: fitted samples by ribbon
//! (one colour and shape each), left-out samples by phase (grey, open).

use plotters::style::RGBColor;

use crate::report::plot::{desaturate, escape, fmt_num, Layer, Marker, PALETTE, SHAPES};
use crate::report::scaling::SampleRecord;

/// Ribbons `(h/W, W, L)` in a fixed order, with their marker. `L` is named
/// in the legend only when the campaign has more than one length.
pub(super) struct Ribbons {
    keys: Vec<(f64, f64, f64)>,
    several_lengths: bool,
}

impl Ribbons {
    pub(super) fn new(used: &[&SampleRecord]) -> Self {
        let (mut keys, _) = crate::report::scaling::ribbons_of(used);
        keys.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then(a.0.total_cmp(&b.0))
                .then(a.2.total_cmp(&b.2))
        });
        let several_lengths = keys.iter().any(|k| k.2 != keys[0].2);
        Ribbons {
            keys,
            several_lengths,
        }
    }

    pub(super) fn marker(&self, k: usize) -> Marker {
        Marker {
            shape: SHAPES[k % SHAPES.len()],
            color: PALETTE[k % PALETTE.len()],
            filled: true,
            size: 4,
        }
    }

    pub(super) fn label(&self, k: usize) -> String {
        let (h, w, l) = self.keys[k];
        let mut s = format!("h/W = {}, W = {} cm", fmt_num(h), fmt_num(w * 100.0));
        if self.several_lengths {
            s.push_str(&format!(", L = {} cm", fmt_num(l * 100.0)));
        }
        s
    }

    /// One points layer per ribbon of `f(sample)` (skipping `None`).
    pub(super) fn layers(
        &self,
        used: &[&SampleRecord],
        f: impl Fn(&SampleRecord) -> Option<(f64, f64)>,
        labelled: bool,
        keep: impl Fn(&SampleRecord) -> bool,
    ) -> Vec<Layer> {
        let mut out = Vec::new();
        for k in 0..self.keys.len() {
            let mut inc = Vec::new();
            let mut exc = Vec::new();
            for s in used.iter().filter(|s| s.ribbon() == self.keys[k]) {
                if let Some(p) = f(s) {
                    if keep(s) {
                        inc.push(p);
                    } else {
                        exc.push(p);
                    }
                }
            }
            let m = self.marker(k);
            if !exc.is_empty() {
                out.push(Layer::Points {
                    label: None,
                    marker: Marker {
                        color: desaturate(m.color),
                        ..m
                    },
                    pts: exc,
                });
            }
            out.push(Layer::Points {
                label: labelled.then(|| self.label(k)),
                marker: m,
                pts: inc,
            });
        }
        out
    }
}

/// Samples left out of the fits for their phase, grouped by phase (sorted by
/// name): grey open markers, one shape and one legend entry per phase.
pub(super) struct Others<'a> {
    pub(super) phases: Vec<(String, Vec<&'a SampleRecord>)>,
    n_used: usize,
}

pub(super) const OTHER_COLOR: RGBColor = RGBColor(150, 150, 150);

impl<'a> Others<'a> {
    pub(super) fn new(others: &[&'a SampleRecord], n_used: usize) -> Self {
        let mut phases: Vec<(String, Vec<&'a SampleRecord>)> = Vec::new();
        for &s in others {
            match phases.iter_mut().find(|p| p.0 == s.phase) {
                Some(p) => p.1.push(s),
                None => phases.push((s.phase.clone(), vec![s])),
            }
        }
        phases.sort_by(|a, b| a.0.cmp(&b.0));
        Others { phases, n_used }
    }

    /// Layers of `f(sample)` (any number of points per sample), and the
    /// caption sentence saying how many samples of each phase are drawn.
    pub(super) fn layers_multi(
        &self,
        f: impl Fn(&SampleRecord) -> Vec<(f64, f64)>,
        what: &str,
    ) -> (Vec<Layer>, String) {
        let mut layers = Vec::new();
        let mut counts = Vec::new();
        for (k, (phase, samples)) in self.phases.iter().enumerate() {
            let mut pts = Vec::new();
            let mut drawn = 0;
            for s in samples {
                let p: Vec<(f64, f64)> = f(s)
                    .into_iter()
                    .filter(|q| q.0.is_finite() && q.1.is_finite())
                    .collect();
                drawn += usize::from(!p.is_empty());
                pts.extend(p);
            }
            counts.push(format!("{phase}: {drawn} of {}", samples.len()));
            if drawn > 0 {
                layers.push(Layer::Points {
                    label: Some(format!("phase {}, not fitted ({drawn})", escape(phase))),
                    marker: Marker {
                        shape: SHAPES[k % SHAPES.len()],
                        color: OTHER_COLOR,
                        filled: false,
                        size: 4,
                    },
                    pts,
                });
            }
        }
        let note = if self.phases.is_empty() {
            String::new()
        } else {
            format!(
                " Grey open markers: samples left out of the fits for their phase, drawn when \
                 they have {what} ({}).",
                counts.join(", ")
            )
        };
        (layers, note)
    }

    pub(super) fn layers(
        &self,
        f: impl Fn(&SampleRecord) -> Option<(f64, f64)>,
        what: &str,
    ) -> (Vec<Layer>, String) {
        self.layers_multi(|s| f(s).into_iter().collect(), what)
    }

    /// What an empty panel says.
    pub(super) fn empty_note(&self, what: &str) -> String {
        let n_other: usize = self.phases.iter().map(|p| p.1.len()).sum();
        let phases: Vec<String> = self
            .phases
            .iter()
            .map(|(p, v)| format!("{} {}", v.len(), escape(p)))
            .collect();
        let mut s = format!(
            "No sample to draw: none of the {} samples has {what}.",
            self.n_used + n_other
        );
        if n_other > 0 {
            s.push_str(&format!(
                " {} longitudinal; left out for their phase: {}.",
                self.n_used,
                phases.join(", ")
            ));
        }
        s
    }
}
