//! Solvers: sparse linear algebra, Newton with a line search, stability,
//! time integration.

pub mod dynamics;
pub mod linear;
pub mod newton;
pub mod stability;

/// How a solver failed, for every method (quasi-static Newton, implicit and
/// explicit time stepping): the first word of a failed job's stored reason,
/// so failures can be counted by class in the store without parsing prose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureClass {
    /// Energy or velocity blew up (an explicit step beyond its stability limit).
    Diverged,
    /// A NaN or infinity in the state, energy or gradient.
    Nan,
    /// Newton reached its iteration cap, or its line search found no decrease.
    Stalled,
    /// The (shifted) Hessian could not be factorised.
    FactorizationFailed,
}

impl FailureClass {
    /// The class word: `diverged`, `nan`, `stalled`, `factorization_failed`.
    pub fn as_str(&self) -> &'static str {
        match self {
            FailureClass::Diverged => "diverged",
            FailureClass::Nan => "nan",
            FailureClass::Stalled => "stalled",
            FailureClass::FactorizationFailed => "factorization_failed",
        }
    }
}

impl std::fmt::Display for FailureClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl newton::Termination {
    /// The failure class of a Newton run that stopped this way. `Converged`
    /// maps to `Stalled`: it only reaches a failure when a converged state
    /// was rejected (a branch switch that found no wrinkled equilibrium).
    pub fn failure_class(&self) -> FailureClass {
        use newton::Termination::*;
        match self {
            Converged | MaxIterations | Stagnated | Stalled => FailureClass::Stalled,
            NonFinite => FailureClass::Nan,
            FactorizationFailed => FailureClass::FactorizationFailed,
        }
    }
}
