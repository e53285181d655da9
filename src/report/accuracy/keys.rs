//! How the accuracy study groups jobs (samples by their physics, variants
//! by their discretisation and method, read from the jobs' parameters) and
//! the two quantities it measures.

use serde::Serialize;

use super::JobResult;
use crate::experiment::params::Param;
use crate::report::plot::fmt_num;

/// The physical parameters of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleKey {
    pub h_over_w: f64,
    pub width: f64,
    pub length: f64,
    pub tension: f64,
    pub youngs_modulus: f64,
    pub poisson: f64,
}

fn num_param(p: &serde_json::Value, key: &str) -> Result<f64, String> {
    p.get(key)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| format!("params_json has no number `{key}`"))
}

/// A word-valued parameter of a stored job, the parameter table's default
/// where the job leaves it out.
fn word_param(p: &serde_json::Value, key: &str) -> String {
    Param::named(key)
        .map(|param| param.json_or_default(p))
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

impl SampleKey {
    pub fn from_params(p: &serde_json::Value) -> Result<Self, String> {
        Ok(SampleKey {
            h_over_w: num_param(p, "h_over_w")?,
            width: num_param(p, "width")?,
            length: num_param(p, "length")?,
            tension: num_param(p, "tension")?,
            youngs_modulus: num_param(p, "youngs_modulus")?,
            poisson: num_param(p, "poisson")?,
        })
    }

    /// `h/W 0.005, T 0.002`, with `W`, `L`, `E`, `nu` when `full`.
    pub fn label(&self, full: bool) -> String {
        let mut s = format!(
            "h/W {}, T {}",
            fmt_num(self.h_over_w),
            fmt_num(self.tension)
        );
        if full {
            s.push_str(&format!(
                " (W {} cm, L {} cm, E {} GPa, nu {:.4})",
                fmt_num(self.width * 100.0),
                fmt_num(self.length * 100.0),
                fmt_num(self.youngs_modulus / 1e9),
                self.poisson
            ));
        }
        s
    }

    pub fn inv_eps(&self) -> f64 {
        crate::units::inv_eps(self.h_over_w, self.tension)
    }
}

/// How a job discretised and solved its sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantKey {
    /// `random` or `structured`.
    pub mesh: String,
    /// `springs` or `cst`.
    pub stretch: String,
    /// `hinge` or `shell` (left out of the JSON for hinges, the default,
    /// so a study of hinges reads as before).
    #[serde(skip_serializing_if = "is_hinge")]
    pub bend: String,
    /// `quasistatic`, `implicit` or `explicit`.
    pub method: String,
    /// Dynamic methods: `time_step` in `t0` (`None`: the method's default).
    pub time_step: Option<f64>,
    /// Dynamic methods: `twist_rate` in rad per `t0` (`None`: the default).
    pub twist_rate: Option<f64>,
    /// The node count was chosen automatically (`target_error` given).
    pub auto: bool,
}

impl VariantKey {
    pub fn from_params(p: &serde_json::Value) -> Self {
        let method = word_param(p, "method");
        let dynamic = method != "quasistatic";
        let opt = |k: &str| {
            if dynamic {
                p.get(k).and_then(serde_json::Value::as_f64)
            } else {
                None
            }
        };
        VariantKey {
            mesh: word_param(p, "mesh"),
            stretch: word_param(p, "stretch"),
            bend: word_param(p, "bend"),
            time_step: opt("time_step"),
            twist_rate: opt("twist_rate"),
            method,
            auto: target_error(p).is_some(),
        }
    }

    pub fn is_quasistatic(&self) -> bool {
        self.method == "quasistatic"
    }

    /// The same variant with a fixed node count.
    pub fn fixed(&self) -> VariantKey {
        VariantKey {
            auto: false,
            ..self.clone()
        }
    }

    /// The stretching and bending models: `springs`, `cst shell` (hinges,
    /// the default, are not named).
    fn elements(&self) -> String {
        if is_hinge(&self.bend) {
            self.stretch.clone()
        } else {
            format!("{} {}", self.stretch, self.bend)
        }
    }

    /// `structured cst quasistatic`, `random springs shell explicit dt 0.3 ω 0.001 auto`.
    pub fn label(&self) -> String {
        let mut s = format!("{} {} {}", self.mesh, self.elements(), self.method);
        if let Some(dt) = self.time_step {
            s.push_str(&format!(" dt {}", fmt_num(dt)));
        }
        if let Some(w) = self.twist_rate {
            s.push_str(&format!(" ω {}", fmt_num(w)));
        }
        if self.auto {
            s.push_str(" auto");
        }
        s
    }

    pub(crate) fn order_key(&self) -> (u8, String, String, u64, u64, bool) {
        let rank = match self.method.as_str() {
            "quasistatic" => 0,
            "implicit" => 1,
            "explicit" => 2,
            _ => 3,
        };
        (
            rank,
            self.mesh.clone(),
            self.elements(),
            self.time_step.map_or(0, f64::to_bits),
            self.twist_rate.map_or(0, f64::to_bits),
            self.auto,
        )
    }
}

fn is_hinge(bend: &str) -> bool {
    bend == "hinge"
}

/// `target_error` of an automatically sized job.
pub fn target_error(p: &serde_json::Value) -> Option<f64> {
    p.get("target_error").and_then(serde_json::Value::as_f64)
}

/// The two quantities of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyQuantity {
    AlphaC,
    Lambda,
}

impl StudyQuantity {
    pub const ALL: [StudyQuantity; 2] = [StudyQuantity::AlphaC, StudyQuantity::Lambda];

    pub fn name(self) -> &'static str {
        match self {
            StudyQuantity::AlphaC => "alpha_c",
            StudyQuantity::Lambda => "lambda",
        }
    }

    /// The symbol drawn on figures.
    pub fn symbol(self) -> &'static str {
        match self {
            StudyQuantity::AlphaC => "α_c",
            StudyQuantity::Lambda => "λ/L",
        }
    }

    /// The value of a job and the `results` column it came from (module doc).
    pub fn value(self, quasistatic: bool, r: &JobResult) -> Option<(f64, &'static str)> {
        let pick =
            |v: Option<f64>, src: &'static str| v.filter(|x| x.is_finite()).map(|x| (x, src));
        // lambda_lon is a wrinkle's wavelength: a job whose first
        // instability is another mode (a global loop on a too coarse mesh,
        // a transverse bow) has none to compare.
        if self == StudyQuantity::Lambda && r.phase != "longitudinal" {
            return None;
        }
        match (self, quasistatic) {
            (StudyQuantity::AlphaC, true) => pick(r.alpha_c, "alpha_c"),
            (StudyQuantity::AlphaC, false) => pick(r.alpha_c_amplitude, "alpha_c_amplitude"),
            (StudyQuantity::Lambda, true) => pick(r.lambda_over_l_onset, "lambda_over_l_onset"),
            (StudyQuantity::Lambda, false) => pick(r.lambda_over_l_onset, "lambda_over_l_onset")
                .or_else(|| pick(r.lambda_over_l, "lambda_over_l")),
        }
    }

    pub(crate) fn index(self) -> usize {
        match self {
            StudyQuantity::AlphaC => 0,
            StudyQuantity::Lambda => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::params::{self, Group};

    /// The keys group jobs by the parameter table's groups: the sample key
    /// needs every parameter of the table's sample group (a job without one
    /// is refused, naming it), and the variant key reads the variant group.
    #[test]
    fn keys_cover_the_parameter_tables_groups() {
        let full = serde_json::to_value(crate::experiment::SampleParams::default()).unwrap();
        assert!(SampleKey::from_params(&full).is_ok());
        for param in params::group(Group::Sample) {
            let mut partial = full.clone();
            partial.as_object_mut().unwrap().remove(param.name);
            let err = SampleKey::from_params(&partial).unwrap_err();
            assert!(err.contains(param.name), "{}: {err}", param.name);
        }
        let variant: Vec<&str> = params::group(Group::Variant).map(|p| p.name).collect();
        // `target_error` enters as `auto` (the node count chosen for it).
        assert_eq!(
            variant,
            [
                "mesh",
                "stretch",
                "bend",
                "method",
                "time_step",
                "twist_rate",
                "target_error"
            ]
        );
    }

    /// A job that leaves a word-valued parameter out gets the table's default.
    #[test]
    fn left_out_words_are_the_tables_defaults() {
        let v = VariantKey::from_params(&serde_json::json!({}));
        assert_eq!((v.mesh.as_str(), v.stretch.as_str()), ("random", "springs"));
        assert_eq!(v.bend, "hinge");
        assert!(serde_json::to_value(&v).unwrap().get("bend").is_none());
        assert!(v.is_quasistatic());
    }
}
