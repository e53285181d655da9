//! How a sample's onset was seen: its [`Protocol`] (method, and for the
//! dynamic methods the twist rate, time step and damping), as read from
//! `jobs.params_json`, and the words the methods section names it by.

use serde::{Deserialize, Serialize};

use crate::experiment::params::{
    Method, DEFAULT_DAMPING, DEFAULT_IMPLICIT_STEP, DEFAULT_TWIST_RATE,
};
use crate::report::text::sig;

/// The protocol of one sample: what makes two onsets comparable or not.
///
/// A quasi-static sample finds its onset by stability (`alpha_c`, the
/// lowest Hessian eigenvalue crossing zero) and also records the amplitude
/// onset on the same branch (`alpha_c_amplitude`); a dynamic sample
/// (`implicit`, `explicit`) has only the amplitude onset, seen while the
/// rods turn at `twist_rate`; a continuum sample is the infinite strip's
/// stability onset. The dynamic fields are `None` for the other methods.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Protocol {
    pub method: Method,
    /// Angular velocity of the end-to-end twist, rad per `t0` (the method's
    /// default written out when the job did not set it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_rate: Option<f64>,
    /// Time step in `t0`; `None` for an explicit job on its default rule
    /// (a fraction of the stiffest element's bound, not one number).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// Mass-proportional damping, per `t0` (the default written out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
}

impl Protocol {
    /// The protocol of a job of `method` with the dynamic parameters its
    /// `params_json` holds; the defaults fill in what a dynamic job left
    /// out (the run used them), and are dropped for the other methods.
    pub fn of(
        method: Method,
        twist_rate: Option<f64>,
        time_step: Option<f64>,
        damping: Option<f64>,
    ) -> Protocol {
        if !method.is_dynamic() {
            return Protocol {
                method,
                ..Protocol::default()
            };
        }
        let default_step = (method == Method::Implicit).then_some(DEFAULT_IMPLICIT_STEP);
        Protocol {
            method,
            twist_rate: Some(twist_rate.unwrap_or(DEFAULT_TWIST_RATE)),
            time_step: time_step.or(default_step),
            damping: Some(damping.unwrap_or(DEFAULT_DAMPING)),
        }
    }

    /// Whether the onset is the dynamic one (seen by amplitude at a rate).
    pub fn is_dynamic(&self) -> bool {
        self.method.is_dynamic()
    }

    /// `"quasi-static"`, `"continuum"`, or for a dynamic protocol its
    /// method and rate, with the time step and damping when they are not
    /// the method's defaults: `"implicit, ω = 1e-4 /t0, Δt = 5 t0"`.
    pub fn label(&self) -> String {
        match self.method {
            Method::Quasistatic => "quasi-static".into(),
            Method::Continuum => "continuum".into(),
            Method::Implicit | Method::Explicit => {
                let mut s = format!(
                    "{}, ω = {} /t0",
                    self.method,
                    self.twist_rate.map_or("?".into(), |w| format!("{w:e}"))
                );
                let default_step =
                    (self.method == Method::Implicit).then_some(DEFAULT_IMPLICIT_STEP);
                if self.time_step != default_step {
                    let step = self
                        .time_step
                        .map_or("auto".into(), |d| format!("{} t0", sig(d, 3)));
                    s.push_str(&format!(", Δt = {step}"));
                }
                if let Some(c) = self.damping.filter(|&c| c != DEFAULT_DAMPING) {
                    s.push_str(&format!(", c = {} /t0", sig(c, 3)));
                }
                s
            }
        }
    }

    /// The order groups are listed in: quasi-static, continuum, then the
    /// dynamic protocols by method, rate, step and damping.
    pub(crate) fn order(&self, other: &Protocol) -> std::cmp::Ordering {
        let rank = |m: Method| match m {
            Method::Quasistatic => 0,
            Method::Continuum => 1,
            Method::Implicit => 2,
            Method::Explicit => 3,
        };
        let num = |x: Option<f64>| x.unwrap_or(f64::NEG_INFINITY);
        rank(self.method)
            .cmp(&rank(other.method))
            .then(num(self.twist_rate).total_cmp(&num(other.twist_rate)))
            .then(num(self.time_step).total_cmp(&num(other.time_step)))
            .then(num(self.damping).total_cmp(&num(other.damping)))
    }
}
