//! The parameters of one sample, declared once. Everything here can change
//! a result, so all of it is part of the canonical job id (see `sweep`).
//!
//! [`SampleParams`] and its table [`PARAMS`] come from one declaration,
//! `sample_params!` below: each item is a field (its docs, serde rule, type
//! and default) and its [`Spec`] (unit, one-line help, domain, and where it
//! appears: a sweep key, a `simulate` flag, a report grouping). The sweep
//! keys (`sweep`), the `simulate` / `bench sample` flags (`cli::simulate`),
//! [`SampleParams::validate`] and the report's grouping keys ([`group`])
//! all read the table, so adding a parameter is one item here and the
//! physics that uses it.
//!
//! A parameter at its default is left out of the job id when its item says
//! `skip_serializing_if` (`defaults::NAME::is` for a value with a default,
//! `Option::is_none` for an optional one): a new parameter must be, so the
//! ids of earlier jobs still hold.
//!
//! Files: this one (the table, [`Param`], [`SampleParams`]'s methods and
//! validation); `spec` (the declarative types of an item: [`Spec`],
//! [`Domain`], [`Bound`], [`InSweep`], [`Flag`], [`Group`], [`Value`] and
//! the [`Field`] kinds); `choices` (the parameters that are choices:
//! [`Method`], [`Observe`], [`Probe`], and the dynamic defaults);
//! `rules` (the limits and the checks across parameters the table's
//! items name). `spec`, `choices` and `rules` use nothing of each other
//! but `spec`'s kinds, and of this file only the [`SampleParams`] type
//! their checks take.

mod choices;
mod rules;
mod spec;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

use crate::mechanics::{BendModel, StretchModel};
use crate::mesh::MeshKind;

pub use choices::{
    Method, Observe, Probe, DEFAULT_DAMPING, DEFAULT_IMPERFECTION, DEFAULT_IMPLICIT_STEP,
    DEFAULT_TWIST_RATE, EXPLICIT_SAFETY,
};
use rules::{
    check_nodes, check_twist_steps, dynamic_only, length_exceeds_width,
    onset_ratios_are_quasistatic, probe_is_quasistatic, probe_only,
};
pub use rules::{
    min_nodes, MAX_MESH_JITTER, MAX_NODES, MAX_TWIST_STEPS, MIN_NODES, MIN_STRESS_ONSET_RATIO,
};
pub use spec::{Bound, Check, Domain, Field, Flag, Group, InSweep, Spec, Value};

/// Declares [`SampleParams`], its `Default`, the module `defaults` (one
/// module per field with `value()` and `is(&v)`, which serde attributes
/// name) and the table [`PARAMS`], from one item per parameter.
macro_rules! sample_params {
    (
        $(#[$smeta:meta])*
        pub struct SampleParams {
            $( $(#[$meta:meta])* $field:ident: $ty:ty = $default:expr => $spec:expr; )*
        }
    ) => {
        $(#[$smeta])*
        pub struct SampleParams {
            $( $(#[$meta])* pub $field: $ty, )*
        }

        /// Each parameter's default: `defaults::NAME::value()`, and
        /// `defaults::NAME::is(&v)` (whether `v` is it).
        pub mod defaults {
            $(
                #[allow(missing_docs)]
                pub mod $field {
                    #[allow(unused_imports)]
                    use super::super::*;
                    /// The default.
                    pub fn value() -> $ty {
                        $default
                    }
                    /// Whether `v` is the default.
                    pub fn is(v: &$ty) -> bool {
                        *v == value()
                    }
                }
            )*
        }

        impl Default for SampleParams {
            fn default() -> Self {
                SampleParams {
                    $( $field: defaults::$field::value(), )*
                }
            }
        }

        /// Every parameter, in field order.
        pub static PARAMS: &[Param] = &[
            $(
                Param {
                    name: stringify!($field),
                    spec: $spec,
                    get: |p| Field::to_value(&p.$field),
                    set: |p, v| {
                        p.$field = Field::from_value(v)
                            .expect("a value of the parameter's kind (parsed by its domain)")
                    },
                    parse_word: <$ty as Field>::parse_word,
                },
            )*
        ];
    };
}

sample_params! {
    /// One ribbon at one tension, and how it is discretised and solved.
    ///
    /// Defaults are the `W = 2.54 cm`, `h/W = 0.01`, `L = 45.7 cm`,
    /// `E = 3.4 GPa`, `nu = 1/3` reference ribbon at `T = 0.002`
    /// (`1/eps = 20`, longitudinal wrinkles in the continuum and on every
    /// discretisation; at the former `T = 0.005`, `1/eps = 50`, the
    /// continuum's mode is transverse).
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct SampleParams {
        /// Thickness ratio `h/W`.
        h_over_w: f64 = 0.01 => Spec {
            var: "RATIO",
            help: "Thickness ratio h/W, in (0, 1).",
            what: "a thickness ratio h/W in (0, 1)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1.0)),
            sweep: InSweep::Axis,
            group: Group::Sample,
            continuum: true,
            ..Spec::BASE
        };
        /// Width `W` in metres.
        width: f64 = 0.0254 => Spec {
            unit: "m",
            var: "M",
            help: "Ribbon width W in metres.",
            what: "a positive width in metres",
            domain: Domain::POSITIVE,
            sweep: InSweep::Axis,
            group: Group::Sample,
            continuum: true,
            ..Spec::BASE
        };
        /// Length `L` in metres.
        length: f64 = 0.457 => Spec {
            unit: "m",
            var: "M",
            help: "Ribbon length L in metres (> W).",
            what: "a positive length in metres",
            domain: Domain::POSITIVE,
            group: Group::Sample,
            rule: Some(length_exceeds_width),
            continuum: true,
            ..Spec::BASE
        };
        /// Tensional strain `T = F / (E h W)`.
        tension: f64 = 0.002 => Spec {
            var: "T",
            help: "Tensional strain T = F / (E h W), in (0, 1).",
            what: "a tensional strain in (0, 1)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1.0)),
            sweep: InSweep::Axis,
            group: Group::Sample,
            continuum: true,
            ..Spec::BASE
        };
        /// Young's modulus `E` in pascals.
        youngs_modulus: f64 = 3.4e9 => Spec {
            unit: "Pa",
            var: "PA",
            help: "Young's modulus E in pascals.",
            what: "a positive modulus in pascals",
            domain: Domain::POSITIVE,
            group: Group::Sample,
            continuum: true,
            ..Spec::BASE
        };
        /// Poisson's ratio `nu`.
        poisson: f64 = 1.0 / 3.0 => Spec {
            var: "NU",
            help: "Poisson's ratio, in (-1, 0.5).",
            what: "a number in (-1, 0.5)",
            domain: Domain::real(Bound::Open(-1.0), Bound::Open(0.5)),
            group: Group::Sample,
            continuum: true,
            ..Spec::BASE
        };
        /// Target node count of the mesh (the mesh reports the count it reached).
        nodes: usize = 11250 => Spec {
            var: "N|auto",
            help: "Target node count of the mesh, from the mesh's floor (358 random, 604 structured for L/W = 18; more for longer ribbons) to 2000000, or `auto`: the structured CST mesh that resolves the predicted mode to --target-error.",
            what: "an integer node count in 50..=2000000",
            domain: Domain::Nodes,
            rule: Some(check_nodes),
            ..Spec::BASE
        };
        /// Mesh kind.
        mesh: MeshKind = MeshKind::Random => Spec {
            var: "KIND",
            help: "Mesh kind: random (blue noise + Delaunay) or structured (triangular lattice).",
            domain: Domain::Choice(&["random", "structured"]),
            group: Group::Variant,
            ..Spec::BASE
        };
        /// Mirror-symmetric node set under `x -> -x` (random meshes).
        mirror: bool = true => Spec {
            help: "Do not mirror the random node set under x -> -x (breaks the pitchfork symmetry).",
            domain: Domain::Bool,
            flag: Flag::Negated,
            ..Spec::BASE
        };
        /// Seed of every random choice of this sample (mesh sampling, perturbations).
        seed: u64 = 1 => Spec {
            var: "SEED",
            help: "Seed of every random choice (mesh sampling, perturbations).",
            what: "a non-negative integer",
            domain: Domain::Count { lo: 0, hi: u64::MAX },
            sweep: InSweep::Seed,
            ..Spec::BASE
        };
        /// Stretching model.
        stretch: StretchModel = StretchModel::Springs => Spec {
            var: "MODEL",
            help: "Stretching model: springs (Van Gelder, the published model) or cst (exact E and nu).",
            domain: Domain::Choice(&["springs", "cst"]),
            group: Group::Variant,
            ..Spec::BASE
        };
        /// Bending model: hinges (the published model, calibrated on the
        /// mesh; bending Poisson ratio about -1/3 whatever `poisson` is) or
        /// shell elements (the plate's energy with `poisson`, no
        /// calibration; `mechanics::shell`). Left out of the id at its
        /// default.
        #[serde(default = "defaults::bend::value", skip_serializing_if = "defaults::bend::is")]
        bend: BendModel = BendModel::Hinge => Spec {
            var: "MODEL",
            help: "Bending model: hinge (dihedral hinges calibrated on the mesh, the published model; bending Poisson ratio about -1/3) or shell (the plate's energy with the material's Poisson ratio, no calibration).",
            domain: Domain::Choice(&["hinge", "shell"]),
            group: Group::Variant,
            ..Spec::BASE
        };
        /// Largest confinement `alpha` the twist protocol may reach (a sample
        /// stops at `max(1.25 alpha_c, max(stress_alphas))` if that is smaller).
        alpha_max: f64 = 150.0 => Spec {
            var: "ALPHA",
            help: "Largest confinement alpha = eta^2 / T the twist may reach; the sample stops at max(1.25 alpha_c, largest stress confinement) when that is smaller.",
            what: "a confinement in (0, 1e4)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1e4)),
            ..Spec::BASE
        };
        /// Largest confinement increment of the wrinkled branch's adaptive
        /// steps before the wavelength is read; the helicoid is solved only at
        /// the stress confinements and around the predicted onset (dynamic
        /// runs sample their states on a grid of this spacing).
        alpha_step: f64 = 2.0 => Spec {
            var: "ALPHA",
            help: "Largest confinement increment on the wrinkled branch before the wavelength is read (the helicoid is solved only at the stress confinements and around the predicted onset).",
            what: "a confinement step in (0, 1e4)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1e4)),
            rule: Some(check_twist_steps),
            ..Spec::BASE
        };
        /// Confinements at which the centreline stress is recorded.
        stress_alphas: Vec<f64> = vec![30.0, 40.0, 50.0, 60.0] => Spec {
            var: "A,B,..",
            help: "Confinements at which the centreline stress is recorded.",
            what: "a confinement in (0, 1e4)",
            domain: Domain::Reals {
                lo: Bound::Open(0.0),
                hi: Bound::Open(1e4),
                plural: "confinements",
                list: "a list of confinements in (0, 1e4)",
            },
            ..Spec::BASE
        };
        /// Confinements, as multiples of the sample's own onset `alpha_c`, at
        /// which the centreline stress is also recorded (quasi-static only):
        /// every sample gets post-buckling points, whatever its onset, where
        /// fixed confinements miss the thick ribbons whose onset lies above
        /// them. Relative to the measured onset, not the continuum's
        /// prediction, so a mesh's bias on `alpha_c` cannot put a point on
        /// the helicoid. Multiples beyond `alpha_max / alpha_c` are not
        /// reached and record nothing. Left out of the id when empty.
        #[serde(default = "defaults::stress_onset_ratios::value", skip_serializing_if = "defaults::stress_onset_ratios::is")]
        stress_onset_ratios: Vec<f64> = Vec::new() => Spec {
            unit: "alpha_c",
            var: "R,S,..",
            help: "Multiples of the sample's own onset alpha_c at which the centreline stress is also recorded (quasi-static; beyond alpha_max nothing is recorded), e.g. 1.1,1.25,1.5.",
            what: "a multiple of alpha_c in [1.05, 10]",
            domain: Domain::Reals {
                lo: Bound::Closed(MIN_STRESS_ONSET_RATIO),
                hi: Bound::Closed(10.0),
                plural: "multiples of alpha_c",
                list: "a list of multiples of alpha_c in [1.05, 10]",
            },
            rule: Some(onset_ratios_are_quasistatic),
            ..Spec::BASE
        };
        /// Wrinkle amplitude, in units of the thickness `h`, that defines the
        /// amplitude-based onset.
        #[serde(default = "defaults::amplitude_threshold::value")]
        amplitude_threshold: f64 = 0.1 => Spec {
            unit: "h",
            var: "H",
            help: "Wrinkle amplitude (units of the thickness h) that defines the amplitude-based onset.",
            what: "an amplitude in (0, 1e3) (units of h)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1e3)),
            sweep: InSweep::No,
            ..Spec::BASE
        };
        /// Relative tolerance on `alpha_c` of the stability criterion.
        #[serde(default = "defaults::onset_tolerance::value")]
        onset_tolerance: f64 = 1e-4 => Spec {
            var: "REL",
            help: "Relative tolerance on alpha_c of the stability criterion.",
            what: "a relative tolerance in (1e-12, 0.1)",
            domain: Domain::real(Bound::Open(1e-12), Bound::Open(0.1)),
            sweep: InSweep::No,
            ..Spec::BASE
        };
        /// How much of the sample to compute: `full` (the default) or `onset`
        /// (stop once the onset is refined and its mode classified, without
        /// following the wrinkled branch). Left out of the canonical job
        /// parameters when `full`, so job ids from before it existed still hold.
        #[serde(default, skip_serializing_if = "Observe::is_full")]
        observe: Observe = Observe::Full => Spec {
            var: "WHAT",
            help: "What to compute: full (onset, then the wrinkled branch) or onset (stop after the onset and its mode).",
            domain: Domain::Choice(&["full", "onset"]),
            ..Spec::BASE
        };
        /// How equilibrium is reached: `quasistatic` (the default: Newton at
        /// each twist step), or time integration of Newton's second law,
        /// `implicit` (backward Euler) or `explicit` (velocity Verlet); see
        /// `experiment::dynamic`; or `continuum`, the infinite strip's
        /// onset without a mesh (`experiment::continuum`). Left out of the
        /// canonical job parameters when `quasistatic`, like `observe`, so
        /// earlier job ids still hold.
        #[serde(default, skip_serializing_if = "Method::is_quasistatic")]
        method: Method = Method::Quasistatic => Spec {
            var: "METHOD",
            help: "How states are reached: quasistatic (equilibria), time integration of Newton's second law, implicit (backward Euler) or explicit (velocity Verlet), or continuum (the infinite strip's onset, as `ribbon onset`: no mesh, no post-buckling quantities).",
            domain: Domain::Choice(&["quasistatic", "implicit", "explicit", "continuum"]),
            group: Group::Variant,
            continuum: true,
            ..Spec::BASE
        };
        /// Time step of the dynamic methods, in `t0 = W sqrt(rho / E)`. `None`:
        /// [`EXPLICIT_SAFETY`] times the stiffest element's bound for
        /// `explicit` (see `solver::dynamics::stable_step_estimate`),
        /// [`DEFAULT_IMPLICIT_STEP`] for `implicit`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        time_step: Option<f64> = None => Spec {
            unit: "t0",
            var: "T0",
            help: "Dynamic methods: time step in t0 = W sqrt(rho/E) [default: explicit 0.5 x the stiffest element's bound, implicit 20].",
            what: "a time step in (0, 1e6) (units of t0)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1e6)),
            group: Group::Variant,
            applies: Some(dynamic_only),
            ..Spec::BASE
        };
        /// Angular velocity `omega = d theta / dt` of the end-to-end twist
        /// (rad per `t0`) of the dynamic methods: the rods turn at a constant
        /// rate, as in the published method (`alpha` then grows as `t^2`).
        /// `None`: [`DEFAULT_TWIST_RATE`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        twist_rate: Option<f64> = None => Spec {
            unit: "rad/t0",
            var: "RAD_PER_T0",
            help: "Dynamic methods: angular velocity d theta/dt of the end-to-end twist, rad per t0 [default: 1e-3].",
            what: "a twist rate in (0, 1) (rad per t0)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1.0)),
            group: Group::Variant,
            applies: Some(dynamic_only),
            ..Spec::BASE
        };
        /// Mass-proportional damping coefficient `c` of the dynamic methods
        /// (force `-c M v`; units of `1 / t0`). `None`: [`DEFAULT_DAMPING`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        damping: Option<f64> = None => Spec {
            unit: "1/t0",
            var: "PER_T0",
            help: "Dynamic methods: mass-proportional damping c (force -c M v), per t0 [default: 0.005].",
            what: "a number in [0, 1e6)",
            domain: Domain::real(Bound::Closed(0.0), Bound::Open(1e6)),
            applies: Some(dynamic_only),
            ..Spec::BASE
        };
        /// Imperfection of the dynamic methods: a seeded, fixed out-of-helicoid
        /// load that breaks the mirror symmetry so wrinkles can grow (see
        /// `experiment::dynamic`), as a force per unit area in units of
        /// `(h/W) T E h / W` (proportional to the tension, which resists it).
        /// `None`: [`DEFAULT_IMPERFECTION`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        imperfection: Option<f64> = None => Spec {
            unit: "(h/W) T E h / W",
            var: "LOAD",
            help: "Dynamic methods: symmetry-breaking imperfection load per area, units of (h/W) T E h / W [default: 2e-3].",
            what: "a number in [0, 1e6)",
            domain: Domain::real(Bound::Closed(0.0), Bound::Open(1e6)),
            applies: Some(dynamic_only),
            ..Spec::BASE
        };
        /// Newton iteration cap of every equilibrium (quasi-static) or time
        /// step (implicit). `None`: the solver's default (60).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        newton_max_iterations: Option<usize> = None => Spec {
            var: "N",
            help: "Newton iteration cap per equilibrium or implicit time step [default: 60].",
            what: "an integer iteration cap in 1..=100000",
            domain: Domain::Count { lo: 1, hi: 100_000 },
            ..Spec::BASE
        };
        /// The relative error on `alpha_c` and `lambda_lon` that `nodes` was
        /// chosen for by `nodes = "auto"` (`experiment::resolution`); `None`
        /// when the node count was given. Kept in the id so an automatic mesh
        /// is told apart from the same count given by hand, and left out when
        /// `None` so earlier ids hold.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        target_error: Option<f64> = None => Spec {
            var: "REL",
            help: "With --nodes auto: relative error on alpha_c and lambda_lon to size the mesh for.",
            what: "a relative error in (1e-4, 0.5) (with nodes = \"auto\")",
            domain: Domain::real(Bound::Open(1e-4), Bound::Open(0.5)),
            group: Group::Variant,
            ..Spec::BASE
        };
        /// Newton's Armijo backtracking line search (default on). Off: every
        /// Newton step is taken in full, to chart Newton without the line
        /// search (the stability study). Left out of the job id when on.
        #[serde(default = "defaults::line_search::value", skip_serializing_if = "defaults::line_search::is")]
        line_search: bool = true => Spec {
            help: "Take every Newton step in full (no backtracking line search).",
            domain: Domain::Bool,
            flag: Flag::Negated,
            ..Spec::BASE
        };
        /// Seeded random displacement of the mesh's interior nodes, as a
        /// fraction of the spacing (see `mesh::Mesh::jittered`): poorly shaped
        /// triangles for the stability study. `None`: the mesh as generated.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mesh_jitter: Option<f64> = None => Spec {
            unit: "spacing",
            var: "FRACTION",
            help: "Move the free nodes of the mesh by a seeded random fraction of the spacing, in [0, 0.4] (poorly shaped triangles; the clamps stay).",
            what: "a jitter in [0, 0.4] (a fraction of the mesh spacing)",
            domain: Domain::real(Bound::Closed(0.0), Bound::Closed(MAX_MESH_JITTER)),
            ..Spec::BASE
        };
        /// Instead of the twist protocol, a numerical probe of the method (see
        /// `experiment::probe`). `None`: the sample itself.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        probe: Option<Probe> = None => Spec {
            help: "Instead of the twist protocol, a numerical probe of the method: explicit_step.",
            domain: Domain::Choice(&["explicit_step"]),
            flag: Flag::No,
            rule: Some(probe_is_quasistatic),
            ..Spec::BASE
        };
        /// Confinement of the equilibrium a probe starts from. `None`: 0 (the
        /// untwisted ribbon under tension).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        probe_alpha: Option<f64> = None => Spec {
            help: "Confinement of the equilibrium a probe starts from [default: 0].",
            what: "a confinement in [0, 1e4)",
            domain: Domain::real(Bound::Closed(0.0), Bound::Open(1e4)),
            flag: Flag::No,
            applies: Some(probe_only),
            ..Spec::BASE
        };
        /// The quasi-static protocol's first helicoid probe, as a multiple of
        /// the continuum onset (`lsa`; 24, the thin limit, when it has none):
        /// above the onset of every discretisation measured (the published
        /// random springs sit 7-8 % below the continuum, structured CST
        /// within 5 % of it), so that the refinement starts on the unstable
        /// side, close enough for few steps. A mesh further below the
        /// continuum wants it lower, one far above higher (stable probes
        /// grow by 1.1 until one is unstable). Left out of the id at its
        /// default.
        #[serde(default = "defaults::onset_probe::value", skip_serializing_if = "defaults::onset_probe::is")]
        onset_probe: f64 = 1.06 => Spec {
            unit: "alpha_c (continuum)",
            var: "RATIO",
            help: "Quasi-static protocol: first helicoid probe, as a multiple of the continuum onset alpha_c (above the mesh's onset starts the refinement on its unstable side).",
            what: "a multiple of the continuum onset in (0, 10)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(10.0)),
            ..Spec::BASE
        };
    }
}

/// One parameter of [`SampleParams`]: its name (the field, the sweep key;
/// flags use dashes), what it is, and how it is read and set.
#[derive(Debug)]
pub struct Param {
    /// The field name, as in sweep files and `jobs.params_json`.
    pub name: &'static str,
    /// Unit, domain and where the parameter appears.
    pub spec: Spec,
    /// The value in `p` (`None`: an optional parameter left unset).
    pub get: fn(&SampleParams) -> Option<Value>,
    /// Write a value of this parameter's kind into `p`.
    pub set: fn(&mut SampleParams, &Value),
    /// Parse a word (a choice's name) into a value, with the type's own
    /// error; parameters that are not choices refuse every word.
    pub parse_word: fn(&str) -> Result<Value, String>,
}

impl Param {
    /// The parameter called `name`.
    pub fn named(name: &str) -> Option<&'static Param> {
        PARAMS.iter().find(|p| p.name == name)
    }

    /// The command-line flag, `--h-over-w` (`--no-mirror` for a negated switch).
    pub fn flag(&self) -> String {
        let dashed = self.name.replace('_', "-");
        match self.spec.flag {
            Flag::Negated => format!("no-{dashed}"),
            _ => dashed,
        }
    }

    /// The default value (`None`: an optional parameter, unset).
    pub fn default_value(&self) -> Option<Value> {
        (self.get)(&SampleParams::default())
    }

    /// The value of this parameter in a stored `params_json` object, or its
    /// default where the object leaves it out (as ids do at the default):
    /// what reports group by, without a separate copy of the defaults.
    pub fn json_or_default(&self, params: &serde_json::Value) -> serde_json::Value {
        use serde_json::Value as Json;
        if let Some(v) = params.get(self.name) {
            return v.clone();
        }
        match self.default_value() {
            None => Json::Null,
            Some(Value::Real(x)) => Json::from(x),
            Some(Value::Count(n)) => Json::from(n),
            Some(Value::Bool(b)) => Json::Bool(b),
            Some(Value::Word(w)) => Json::String(w),
            Some(Value::Reals(xs)) => Json::from(xs),
        }
    }

    /// Check this parameter of `p`: where it applies, its domain, its rule.
    fn check(&self, p: &SampleParams) -> Result<(), String> {
        let value = (self.get)(p);
        if p.method == Method::Continuum && !self.spec.continuum && value != self.default_value() {
            return Err(continuum_refuses());
        }
        if value.is_some() {
            if let Some(applies) = self.spec.applies {
                applies(p)?;
            }
        }
        let what = self.spec.what;
        match (&self.spec.domain, &value) {
            (Domain::Real { .. }, Some(Value::Real(x))) => {
                if !x.is_finite() {
                    return Err(format!("must be a finite number, got {x}"));
                }
                if !self.spec.domain.holds(*x) {
                    return Err(format!("must be {what}, got {x}"));
                }
            }
            (Domain::Count { lo, hi }, Some(Value::Count(n))) if !(lo..=hi).contains(&n) => {
                return Err(format!("must be {what}, got {n}"));
            }
            (Domain::Reals { list, .. }, Some(Value::Reals(xs))) => {
                if let Some(x) = xs.iter().find(|x| !x.is_finite()) {
                    return Err(format!("must be a finite number, got {x}"));
                }
                if let Some(x) = xs.iter().find(|&&x| !self.spec.domain.holds(x)) {
                    return Err(format!("must be {list}, got {x}"));
                }
            }
            _ => {}
        }
        match self.spec.rule {
            Some(rule) => rule(p),
            None => Ok(()),
        }
    }
}

/// Why a parameter is refused with `method = "continuum"` (after its
/// name): the strip reads only its own parameters, and a value it would
/// ignore is refused so that no setting is dropped silently.
pub fn continuum_refuses() -> String {
    let reads: Vec<&str> = PARAMS
        .iter()
        .filter(|p| p.spec.continuum && p.name != "method")
        .map(|p| p.name)
        .collect();
    format!(
        "does not apply to method \"continuum\": the infinite strip's onset builds no mesh and runs no solver or twist protocol, and reads only {}; leave it out",
        reads.join(", ")
    )
}

/// The parameters reports group jobs by, `group` (`Sample`: which ribbon;
/// `Variant`: how it was discretised and solved), in table order.
pub fn group(group: Group) -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(move |p| p.spec.group == group)
}

impl SampleParams {
    /// Length in units of the width, `L / W`.
    pub fn aspect(&self) -> f64 {
        self.length / self.width
    }

    /// Bendability `1/eps = T (W/h)^2`.
    pub fn inv_eps(&self) -> f64 {
        crate::units::inv_eps(self.h_over_w, self.tension)
    }

    /// The twist rate of a dynamic sample (its default if unset).
    pub fn twist_rate_or_default(&self) -> f64 {
        self.twist_rate.unwrap_or(DEFAULT_TWIST_RATE)
    }

    /// The damping of a dynamic sample (its default if unset).
    pub fn damping_or_default(&self) -> f64 {
        self.damping.unwrap_or(DEFAULT_DAMPING)
    }

    /// The imperfection of a dynamic sample (its default if unset).
    pub fn imperfection_or_default(&self) -> f64 {
        self.imperfection.unwrap_or(DEFAULT_IMPERFECTION)
    }

    /// Switch to `method` and write out the dynamic parameters' defaults
    /// (twist rate, damping, imperfection, and the implicit step), so they
    /// are in the job id: a later change of a default then makes new ids.
    /// The explicit step stays `None`, a rule (a fraction of the mesh's
    /// stiffest-element bound) rather than a number. Quasi-static and
    /// continuum clear them.
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        if !method.is_dynamic() {
            self.time_step = None;
            self.twist_rate = None;
            self.damping = None;
            self.imperfection = None;
        } else {
            self.twist_rate.get_or_insert(DEFAULT_TWIST_RATE);
            self.damping.get_or_insert(DEFAULT_DAMPING);
            self.imperfection.get_or_insert(DEFAULT_IMPERFECTION);
            if method == Method::Implicit {
                self.time_step.get_or_insert(DEFAULT_IMPLICIT_STEP);
            }
        }
        self
    }

    /// Check every parameter against its item in [`PARAMS`] (where it
    /// applies, its domain, its rule across parameters), in table order.
    /// The error names the parameter (as spelled in sweep files; CLI flags
    /// use dashes) and what was expected.
    pub fn validate(&self) -> Result<(), ParamError> {
        for param in PARAMS {
            param.check(self).map_err(|message| ParamError {
                name: param.name,
                message,
            })?;
        }
        Ok(())
    }
}

/// A parameter outside its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{name}` {message}")]
pub struct ParamError {
    /// The parameter's name as spelled in sweep files.
    pub name: &'static str,
    /// What was expected and what was given.
    pub message: String,
}
