//! The parameters that are choices, named as in sweep files and on the
//! command line: [`Method`], [`Observe`], [`Probe`] (each a [`Field`] by
//! `Display` and `FromStr`, as are the mesh kind and the stretch model),
//! and the defaults of the dynamic methods' parameters.

use serde::{Deserialize, Serialize};

use super::spec::{Field, Value};
use crate::mechanics::{BendModel, StretchModel};
use crate::mesh::MeshKind;

/// Choices: named by `Display`, parsed by `FromStr` (whose error the
/// sweep shows as is).
macro_rules! choice_field {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn to_value(&self) -> Option<Value> {
                Some(Value::Word(self.to_string()))
            }
            fn from_value(v: &Value) -> Option<Self> {
                match v {
                    Value::Word(w) => w.parse().ok(),
                    _ => None,
                }
            }
            fn parse_word(s: &str) -> Result<Value, String> {
                s.parse::<$t>().map(|x| Value::Word(x.to_string()))
            }
        }
    )*};
}
choice_field!(MeshKind, StretchModel, BendModel, Method, Observe, Probe);

/// A numerical probe run in place of the twist protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Probe {
    /// The explicit integrator's largest stable time step, by bisection
    /// (`experiment::dynamic::explicit_stable_step`), beside the stiffest
    /// element's estimate.
    ExplicitStep,
}

impl Probe {
    /// The name as in sweep files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Probe::ExplicitStep => "explicit_step",
        }
    }
}

impl std::fmt::Display for Probe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Probe {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "explicit_step" => Ok(Probe::ExplicitStep),
            other => Err(format!("expected \"explicit_step\", got \"{other}\"")),
        }
    }
}

/// How a sample reaches its states (PHYSICS.md, "Solving").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Quasi-static continuation: an equilibrium at each twist step.
    #[default]
    Quasistatic,
    /// Dynamics, backward Euler (a Newton solve per time step).
    Implicit,
    /// Dynamics, velocity Verlet (gradient only; conditionally stable).
    Explicit,
    /// The infinite strip's linear stability analysis (`crate::lsa`, what
    /// `ribbon onset` runs): onset, wavelength and phase without a mesh
    /// (`experiment::continuum`).
    Continuum,
}

impl Method {
    /// Whether this is the default, `quasistatic`.
    pub fn is_quasistatic(&self) -> bool {
        *self == Method::Quasistatic
    }

    /// Whether this integrates Newton's second law (`implicit`, `explicit`):
    /// the methods the dynamic parameters apply to.
    pub fn is_dynamic(&self) -> bool {
        matches!(self, Method::Implicit | Method::Explicit)
    }

    /// The name as in sweep files and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Quasistatic => "quasistatic",
            Method::Implicit => "implicit",
            Method::Explicit => "explicit",
            Method::Continuum => "continuum",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "quasistatic" => Ok(Method::Quasistatic),
            "implicit" => Ok(Method::Implicit),
            "explicit" => Ok(Method::Explicit),
            "continuum" => Ok(Method::Continuum),
            other => Err(format!(
                "expected \"quasistatic\", \"implicit\", \"explicit\" or \"continuum\", got \"{other}\""
            )),
        }
    }
}

/// Fraction of the stiffest element's bound the explicit step defaults to.
/// On the 500-node reference mesh the measured limit is 1.31 times the
/// bound (`tests/dynamics.rs`): 0.5 leaves a factor 2.6 for twisted and
/// compressed states, other meshes and the bound's scatter.
pub const EXPLICIT_SAFETY: f64 = 0.5;
/// Default implicit time step (`t0`). Wrinkles near the onset grow at
/// rates of about `0.01-0.02 / t0`; on an 800-node reference ribbon the
/// amplitude onset moved by 0.24 (0.8 %) from `dt = 5` to `dt = 20`, at a
/// quarter of the cost.
pub const DEFAULT_IMPLICIT_STEP: f64 = 20.0;
/// Default twist rate `omega` (rad / `t0`). The dynamic onset lags the
/// quasi-static one by an amount that grows with the rate; at `1e-3` on an
/// 800-node reference ribbon it is about 5 % (`tests/dynamics.rs`).
pub const DEFAULT_TWIST_RATE: f64 = 1e-3;
/// Default damping `c` (`1 / t0`): below the growth rate of the wrinkles
/// near the onset (`0.01-0.02 / t0`), so damping delays them little, and
/// enough to damp the start-up transient over the twist's time scale.
pub const DEFAULT_DAMPING: f64 = 0.005;
/// Default imperfection (force per area in `(h/W) T E h / W`): its static
/// deflection stays below a tenth of the amplitude threshold up to a few
/// per cent below the onset (0.003-0.009 h on the 800-node reference
/// ribbon, `T = 0.005`), and it starts the wrinkles' growth some 3
/// e-foldings above round-off's floor, which takes half a unit of `alpha`
/// off the lag. The same load on the reference ribbon as the earlier 1e-5
/// in `(h/W) E h / W` (`experiment::dynamic`, "Symmetry and imperfection").
pub const DEFAULT_IMPERFECTION: f64 = 2e-3;

/// How much of a sample to compute (PHYSICS.md: model no more than the question needs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Observe {
    /// Onset, critical mode, then the wrinkled branch: every observable.
    #[default]
    Full,
    /// Onset and critical mode only (`alpha_c`, `lambda_onset`, `sigma_c`, phase).
    Onset,
}

impl Observe {
    /// Whether this is the default, `full`.
    pub fn is_full(&self) -> bool {
        *self == Observe::Full
    }

    /// The name as in sweep files and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            Observe::Full => "full",
            Observe::Onset => "onset",
        }
    }
}

impl std::fmt::Display for Observe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Observe {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "full" => Ok(Observe::Full),
            "onset" => Ok(Observe::Onset),
            other => Err(format!("expected \"full\" or \"onset\", got \"{other}\"")),
        }
    }
}
