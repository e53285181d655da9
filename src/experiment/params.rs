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

use serde::{Deserialize, Serialize};

use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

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
    /// `E = 3.4 GPa`, `nu = 1/3` reference ribbon at `T = 0.005`.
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
            ..Spec::BASE
        };
        /// Tensional strain `T = F / (E h W)`.
        tension: f64 = 0.005 => Spec {
            var: "T",
            help: "Tensional strain T = F / (E h W), in (0, 1).",
            what: "a tensional strain in (0, 1)",
            domain: Domain::real(Bound::Open(0.0), Bound::Open(1.0)),
            sweep: InSweep::Axis,
            group: Group::Sample,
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
            ..Spec::BASE
        };
        /// Poisson's ratio `nu`.
        poisson: f64 = 1.0 / 3.0 => Spec {
            var: "NU",
            help: "Poisson's ratio, in (-1, 0.5).",
            what: "a number in (-1, 0.5)",
            domain: Domain::real(Bound::Open(-1.0), Bound::Open(0.5)),
            group: Group::Sample,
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
        /// `experiment::dynamic`. Left out of the canonical job parameters when
        /// `quasistatic`, like `observe`, so earlier job ids still hold.
        #[serde(default, skip_serializing_if = "Method::is_quasistatic")]
        method: Method = Method::Quasistatic => Spec {
            var: "METHOD",
            help: "How states are reached: quasistatic (equilibria), or time integration of Newton's second law, implicit (backward Euler) or explicit (velocity Verlet).",
            domain: Domain::Choice(&["quasistatic", "implicit", "explicit"]),
            group: Group::Variant,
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
        /// `(h/W) E h / W`. `None`: [`DEFAULT_IMPERFECTION`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        imperfection: Option<f64> = None => Spec {
            unit: "(h/W) E h / W",
            var: "LOAD",
            help: "Dynamic methods: symmetry-breaking imperfection load per area, units of (h/W) E h / W [default: 1e-5].",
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

/// A check of a sample's parameters: `Err` says what is wrong.
pub type Check = fn(&SampleParams) -> Result<(), String>;

/// The declarative part of a [`Param`].
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// Physical unit (`""` for a pure number).
    pub unit: &'static str,
    /// The flag's value name in `--help`.
    pub var: &'static str,
    /// One line of help, as `simulate --help` prints it.
    pub help: &'static str,
    /// The valid values in words, for messages: the sweep says
    /// `expected WHAT, got X`, validation `must be WHAT, got X`.
    pub what: &'static str,
    /// The valid values.
    pub domain: Domain,
    /// How a sweep file sets it.
    pub sweep: InSweep,
    /// How the command line sets it.
    pub flag: Flag,
    /// How reports group jobs by it.
    pub group: Group,
    /// Whether the parameter applies to this sample when set: `Err` says
    /// why not (checked before the domain).
    pub applies: Option<Check>,
    /// A rule across parameters, checked after the domain.
    pub rule: Option<Check>,
}

impl Spec {
    /// The defaults items start from: a sweep setting and a flag, no unit,
    /// no grouping, no rule.
    pub const BASE: Spec = Spec {
        unit: "",
        var: "",
        help: "",
        what: "",
        domain: Domain::Bool,
        sweep: InSweep::Setting,
        flag: Flag::Value,
        group: Group::None,
        applies: None,
        rule: None,
    };
}

/// A bound of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Excluded.
    Open(f64),
    /// Included.
    Closed(f64),
}

impl Bound {
    fn below(self, x: f64) -> bool {
        match self {
            Bound::Open(b) => b < x,
            Bound::Closed(b) => b <= x,
        }
    }
    fn above(self, x: f64) -> bool {
        match self {
            Bound::Open(b) => x < b,
            Bound::Closed(b) => x <= b,
        }
    }
}

/// The valid values of a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Domain {
    /// A finite number in an interval.
    Real { lo: Bound, hi: Bound },
    /// A whole number in `lo..=hi`.
    Count { lo: u64, hi: u64 },
    /// `true` or `false`.
    Bool,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A list of distinct finite numbers, each in an interval; `plural`
    /// names them (`distinct confinements`), `list` the whole.
    Reals {
        lo: Bound,
        hi: Bound,
        plural: &'static str,
        list: &'static str,
    },
    /// A node count, at least the mesh's floor ([`min_nodes`]) and at most
    /// [`MAX_NODES`]; sweeps and flags also take `auto`.
    Nodes,
}

impl Domain {
    /// A finite number in `(0, inf)`.
    pub const POSITIVE: Domain = Domain::Real {
        lo: Bound::Open(0.0),
        hi: Bound::Open(f64::INFINITY),
    };

    /// A finite number between `lo` and `hi`.
    pub const fn real(lo: Bound, hi: Bound) -> Domain {
        Domain::Real { lo, hi }
    }

    /// Whether `x` lies in the interval of a `Real` or `Reals` domain.
    pub fn holds(&self, x: f64) -> bool {
        match *self {
            Domain::Real { lo, hi } | Domain::Reals { lo, hi, .. } => {
                x.is_finite() && lo.below(x) && hi.above(x)
            }
            _ => false,
        }
    }
}

/// How a sweep file sets a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InSweep {
    /// One of the three axes of `[grid]` and `[[ribbon]]`.
    Axis,
    /// A key of `[fixed]` or of a block (a list there makes variants).
    Setting,
    /// `seed` in `[fixed]`, with `replicas`.
    Seed,
    /// Not a sweep key.
    No,
}

/// How the command line sets a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flag {
    /// `--name VALUE`.
    Value,
    /// `--no-name`, for a switch that is on by default.
    Negated,
    /// No flag.
    No,
}

/// What a parameter says about a job, for the report's groupings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Which ribbon: the physics of the sample.
    Sample,
    /// How it was discretised and solved: a variant of the method.
    Variant,
    /// Neither.
    None,
}

/// A parameter's value, as sweep files and flags give it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number.
    Real(f64),
    /// A whole number.
    Count(u64),
    /// A switch.
    Bool(bool),
    /// A choice, by name.
    Word(String),
    /// A list of numbers.
    Reals(Vec<f64>),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Count(n) => write!(f, "{n}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Word(w) => f.write_str(w),
            Value::Reals(v) => {
                let parts: Vec<String> = v.iter().map(|x| x.to_string()).collect();
                f.write_str(&parts.join(","))
            }
        }
    }
}

/// A field type of [`SampleParams`] and its [`Value`].
pub trait Field: Sized {
    /// The value (`None` for an unset option).
    fn to_value(&self) -> Option<Value>;
    /// The field from a value of its kind.
    fn from_value(v: &Value) -> Option<Self>;
    /// A choice by name; other kinds refuse words.
    fn parse_word(s: &str) -> Result<Value, String> {
        Err(format!("expected a value, got the word `{s}`"))
    }
}

impl Field for f64 {
    fn to_value(&self) -> Option<Value> {
        Some(Value::Real(*self))
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Real(x) => Some(*x),
            _ => None,
        }
    }
}

impl Field for u64 {
    fn to_value(&self) -> Option<Value> {
        Some(Value::Count(*self))
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Count(n) => Some(*n),
            _ => None,
        }
    }
}

impl Field for usize {
    fn to_value(&self) -> Option<Value> {
        Some(Value::Count(*self as u64))
    }
    fn from_value(v: &Value) -> Option<Self> {
        u64::from_value(v).and_then(|n| usize::try_from(n).ok())
    }
}

impl Field for bool {
    fn to_value(&self) -> Option<Value> {
        Some(Value::Bool(*self))
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }
}

impl Field for Vec<f64> {
    fn to_value(&self) -> Option<Value> {
        Some(Value::Reals(self.clone()))
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Reals(x) => Some(x.clone()),
            _ => None,
        }
    }
}

impl<T: Field> Field for Option<T> {
    fn to_value(&self) -> Option<Value> {
        self.as_ref().and_then(T::to_value)
    }
    fn from_value(v: &Value) -> Option<Self> {
        T::from_value(v).map(Some)
    }
    fn parse_word(s: &str) -> Result<Value, String> {
        T::parse_word(s)
    }
}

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
choice_field!(MeshKind, StretchModel, Method, Observe, Probe);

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

/// The parameters reports group jobs by, `group` (`Sample`: which ribbon;
/// `Variant`: how it was discretised and solved), in table order.
pub fn group(group: Group) -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(move |p| p.spec.group == group)
}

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

/// Largest `mesh_jitter` (fraction of the spacing): beyond about 0.43 two
/// displaced neighbours could fold a triangle over.
pub const MAX_MESH_JITTER: f64 = 0.4;

/// Most twist steps `alpha_max / alpha_step` a sample may take. Every step
/// is an equilibrium that is stored, and the checkpoint carries all of
/// them, so the count bounds time, memory and database size: 10 000 is 130
/// times the reference protocol (75 steps) and about 100 s of equilibria on
/// the coarsest mesh. Beyond it a step such as `1e-300` would allocate a
/// schedule of 10^302 confinements and abort the process.
pub const MAX_TWIST_STEPS: f64 = 10_000.0;

/// Largest node count of a mesh.
pub const MAX_NODES: usize = 2_000_000;

/// Smallest node count of a mesh on any ribbon (the floor of [`min_nodes`]).
pub const MIN_NODES: usize = 50;

/// The coarsest mesh a sample runs on, per mesh kind: `N >= 2 (L/W) A^2 /
/// sqrt(3) + B` nodes, i.e. about `A` nodes across the width (`A` spacings
/// of the equilateral lattice of `N` nodes) plus `B` nodes for the sides of
/// short ribbons. Below it the bending calibration, which measures the
/// hinges whose edges lie more than two spacings from every side, finds
/// none (its constant is NaN) and the first equilibrium fails; at a few
/// nodes across the triangulation fails too. Measured with
/// `cargo run --release --example mesh_floor` (springs and CST, three seeds
/// of the random mesh, `L/W` from 1.2 to 50 in steps of 0.1 node across):
/// the first counts from which every count ran were, random, 64, 85, 122,
/// 175, 349, 699, 971 nodes at `L/W` 3, 4, 6, 9, 18, 36, 50 (4.1 across on
/// long ribbons, 4.3 on short ones), and structured, 55, 78, 117, 210,
/// 303, 584, 1168, 1622 at `L/W` 1.2, 2, 3, 6, 9, 18, 36, 50 (5.3 across, 6.3
/// at 1.2). `(A, B)` puts the floor at or just above each of them.
const MESH_FLOOR: [(MeshKind, f64, f64); 2] = [
    (MeshKind::Random, 4.1, 8.0),
    (MeshKind::Structured, 5.3, 20.0),
];

/// Smallest node count for which a sample on a `kind` mesh of aspect
/// `L/W = aspect` triangulates, calibrates and reaches its first
/// equilibrium (see [`MESH_FLOOR`]); at least [`MIN_NODES`].
pub fn min_nodes(kind: MeshKind, aspect: f64) -> usize {
    let (_, across, sides) = MESH_FLOOR
        .iter()
        .copied()
        .find(|f| f.0 == kind)
        .expect("a floor per mesh kind");
    let n = (2.0 * aspect * across * across / 3f64.sqrt() + sides).ceil();
    if n.is_finite() {
        (n as usize).clamp(MIN_NODES, MAX_NODES)
    } else {
        MAX_NODES
    }
}

/// Nodes across the width of the floor's lattice, for messages.
fn floor_across(kind: MeshKind) -> f64 {
    MESH_FLOOR.iter().find(|f| f.0 == kind).map_or(0.0, |f| f.1)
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
}

impl Method {
    /// Whether this is the default, `quasistatic`.
    pub fn is_quasistatic(&self) -> bool {
        *self == Method::Quasistatic
    }

    /// The name as in sweep files and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Quasistatic => "quasistatic",
            Method::Implicit => "implicit",
            Method::Explicit => "explicit",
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
            other => Err(format!(
                "expected \"quasistatic\", \"implicit\" or \"explicit\", got \"{other}\""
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
/// Default imperfection (force per area in `(h/W) E h / W`): its static
/// deflection stays below a tenth of the amplitude threshold up to a few
/// per cent below the onset (0.003-0.009 h on the 800-node reference
/// ribbon), and it starts the wrinkles' growth some 3 e-foldings above
/// round-off's floor, which takes half a unit of `alpha` off the lag.
pub const DEFAULT_IMPERFECTION: f64 = 1e-5;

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
    /// stiffest-element bound) rather than a number. Quasi-static clears them.
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        if method.is_quasistatic() {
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

/// `length`'s rule: a ribbon is longer than it is wide.
fn length_exceeds_width(p: &SampleParams) -> Result<(), String> {
    if p.length <= p.width {
        return Err(format!(
            "must exceed the width ({} m) for a ribbon, got {} m",
            p.width, p.length
        ));
    }
    Ok(())
}

/// Where the dynamic methods' parameters apply.
fn dynamic_only(p: &SampleParams) -> Result<(), String> {
    if p.method.is_quasistatic() {
        return Err("applies only to method \"implicit\" or \"explicit\"".into());
    }
    Ok(())
}

/// Where `probe_alpha` applies.
fn probe_only(p: &SampleParams) -> Result<(), String> {
    if p.probe.is_none() {
        return Err("applies only to a probe job (`probe = \"explicit_step\"`)".into());
    }
    Ok(())
}

/// `probe`'s rule: a probe replaces the method.
fn probe_is_quasistatic(p: &SampleParams) -> Result<(), String> {
    if p.probe.is_some() && !p.method.is_quasistatic() {
        return Err("a probe runs in place of the method: leave `method` quasistatic".into());
    }
    Ok(())
}

/// `nodes`' rule: the node count against the mesh's floor ([`min_nodes`])
/// and [`MAX_NODES`].
fn check_nodes(p: &SampleParams) -> Result<(), String> {
    let floor = min_nodes(p.mesh, p.aspect());
    if (floor..=MAX_NODES).contains(&p.nodes) {
        return Ok(());
    }
    let why = if p.nodes < floor {
        let across = floor_across(p.mesh);
        format!(
            ": a coarser {} mesh has fewer than about {across} nodes across the width, too few for the bending calibration (no hinge two spacings from the sides) and the first equilibrium",
            p.mesh
        )
    } else {
        String::new()
    };
    Err(format!(
        "must be between {floor} and {MAX_NODES} for a {} mesh of L/W = {:.2}, got {}{why}",
        p.mesh,
        p.aspect(),
        p.nodes
    ))
}

/// `alpha_step`'s rule, against `alpha_max`: at least one step, at most
/// [`MAX_TWIST_STEPS`].
fn check_twist_steps(p: &SampleParams) -> Result<(), String> {
    if p.alpha_step > p.alpha_max {
        return Err(format!(
            "must not exceed alpha_max = {}, got {}: the twist would end after its first step",
            p.alpha_max, p.alpha_step
        ));
    }
    let steps = p.alpha_max / p.alpha_step;
    if steps > MAX_TWIST_STEPS {
        return Err(format!(
            "must be at least alpha_max / {MAX_TWIST_STEPS} = {:?} (at most {MAX_TWIST_STEPS} twist steps, each a stored equilibrium), got {:?}: {steps:.3e} steps",
            p.alpha_max / MAX_TWIST_STEPS,
            p.alpha_step,
        ));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_reference_ribbon() {
        let p = SampleParams::default();
        p.validate().unwrap();
        assert!((p.inv_eps() - 50.0).abs() < 1e-9);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let mut p = SampleParams {
            h_over_w: 0.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "h_over_w");
        p.h_over_w = 0.01;
        p.tension = f64::NAN;
        assert_eq!(p.validate().unwrap_err().name, "tension");
        p.tension = 0.005;
        p.poisson = 0.5;
        assert_eq!(p.validate().unwrap_err().name, "poisson");
        p.poisson = 0.3;
        p.nodes = 3;
        assert_eq!(p.validate().unwrap_err().name, "nodes");
    }

    #[test]
    fn the_twist_takes_one_to_ten_thousand_steps() {
        let p = SampleParams {
            alpha_max: 150.0,
            alpha_step: 1e-300,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "alpha_step");
        assert!(e.message.contains("at most 10000 twist steps"), "{e}");
        assert!(e.message.contains("0.015"), "{e}");
        let edge = SampleParams {
            alpha_step: 0.015,
            ..p.clone()
        };
        edge.validate().unwrap();
        let above = SampleParams {
            alpha_max: 1.0,
            alpha_step: 2.0,
            stress_alphas: vec![],
            ..p.clone()
        };
        let e = above.validate().unwrap_err();
        assert_eq!(e.name, "alpha_step");
        assert!(e.message.contains("must not exceed alpha_max = 1"), "{e}");
        SampleParams {
            alpha_step: 1.0,
            ..above
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn meshes_below_the_floor_are_refused_with_the_reason() {
        let aspect = SampleParams::default().aspect();
        assert_eq!(min_nodes(MeshKind::Random, aspect), 358);
        assert_eq!(min_nodes(MeshKind::Structured, aspect), 604);
        assert_eq!(min_nodes(MeshKind::Random, 1.2), 50);
        for (mesh, nodes) in [(MeshKind::Random, 357), (MeshKind::Structured, 603)] {
            let p = SampleParams {
                mesh,
                nodes,
                ..Default::default()
            };
            let e = p.validate().unwrap_err();
            assert_eq!(e.name, "nodes");
            assert!(e.message.contains(&format!("between {}", nodes + 1)), "{e}");
            assert!(e.message.contains("bending calibration"), "{e}");
            SampleParams {
                nodes: nodes + 1,
                ..p
            }
            .validate()
            .unwrap();
        }
    }

    /// The floor is where samples start to run: at it (on short and long
    /// ribbons, both mesh kinds) the calibration and the first equilibria
    /// work; a random mesh with 4 nodes across the width fails.
    #[test]
    fn samples_run_from_the_mesh_floor() {
        let run = |mesh: MeshKind, aspect: f64, nodes: usize| {
            let p = SampleParams {
                length: aspect * 0.0254,
                mesh,
                nodes,
                alpha_max: 2.0,
                alpha_step: 2.0,
                stress_alphas: vec![],
                observe: Observe::Onset,
                ..Default::default()
            };
            crate::experiment::run_sample(&p, |_| {})
        };
        for mesh in [MeshKind::Random, MeshKind::Structured] {
            for aspect in [1.5, 3.0, 18.0] {
                let n = min_nodes(mesh, aspect);
                let r = run(mesh, aspect, n);
                assert!(r.is_ok(), "{mesh} L/W {aspect} at {n}: {:?}", r.err());
            }
        }
        // Below the floor validation refuses the sample; on such a mesh (4
        // nodes across at L/W = 18: 2 * 18 * 16 / sqrt(3) = 333 nodes) the
        // calibration has no hinge to measure.
        let p = SampleParams {
            nodes: 333,
            ..Default::default()
        };
        let e = run(MeshKind::Random, 18.0, 333).unwrap_err();
        assert!(e.to_string().contains("between 358"), "{e}");
        let mesh = crate::experiment::setup::sample_mesh(&p).unwrap();
        let (_, cal) = crate::experiment::setup::calibrated_ribbon(&p, mesh).unwrap();
        assert_eq!(cal.bend.hinges, 0);
        assert!(cal.bend.c.is_nan());
    }

    #[test]
    fn quasistatic_serialises_without_the_dynamic_keys() {
        let p = SampleParams::default();
        let json = serde_json::to_value(&p).unwrap();
        for key in [
            "method",
            "time_step",
            "twist_rate",
            "damping",
            "imperfection",
            "newton_max_iterations",
            "line_search",
            "mesh_jitter",
            "probe",
            "probe_alpha",
        ] {
            assert!(json.get(key).is_none(), "{key} in {json}");
        }
        // Off, the line search is in the id; a probe reads back.
        let p2 = SampleParams {
            line_search: false,
            probe: Some(Probe::ExplicitStep),
            probe_alpha: Some(10.0),
            ..p.clone()
        };
        p2.validate().unwrap();
        let json2 = serde_json::to_value(&p2).unwrap();
        assert_eq!(json2["line_search"], false);
        assert_eq!(json2["probe"], "explicit_step");
        assert_eq!(serde_json::from_value::<SampleParams>(json2).unwrap(), p2);
        let bad = SampleParams {
            mesh_jitter: Some(0.5),
            ..p.clone()
        };
        assert_eq!(bad.validate().unwrap_err().name, "mesh_jitter");
        let bad = SampleParams {
            probe_alpha: Some(1.0),
            ..p.clone()
        };
        assert_eq!(bad.validate().unwrap_err().name, "probe_alpha");
        let d = p.clone().with_method(Method::Implicit);
        let json = serde_json::to_value(&d).unwrap();
        assert_eq!(json["method"], "implicit");
        assert_eq!(json["time_step"], DEFAULT_IMPLICIT_STEP);
        assert_eq!(json["damping"], DEFAULT_DAMPING);
        let back: SampleParams = serde_json::from_value(json).unwrap();
        assert_eq!(back, d);
        assert_eq!(d.with_method(Method::Quasistatic), p);
    }

    /// Every field is in the table, and each item reads back what it sets:
    /// its default, and its choices by name.
    #[test]
    fn the_table_covers_every_field_and_round_trips() {
        let all = SampleParams {
            time_step: Some(1.0),
            twist_rate: Some(0.1),
            damping: Some(0.1),
            imperfection: Some(0.1),
            newton_max_iterations: Some(5),
            target_error: Some(0.01),
            mesh_jitter: Some(0.1),
            probe: Some(Probe::ExplicitStep),
            probe_alpha: Some(1.0),
            line_search: false,
            observe: Observe::Onset,
            method: Method::Implicit,
            onset_probe: 1.2,
            ..Default::default()
        };
        let json = serde_json::to_value(&all).unwrap();
        let fields: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut names: Vec<&str> = PARAMS.iter().map(|p| p.name).collect();
        names.sort();
        assert_eq!(fields, names);
        for param in PARAMS {
            let mut p = SampleParams::default();
            if let Some(v) = (param.get)(&all) {
                (param.set)(&mut p, &v);
                assert_eq!((param.get)(&p), Some(v), "{}", param.name);
            }
            if let Domain::Choice(names) = param.spec.domain {
                for name in names {
                    let v = (param.parse_word)(name).unwrap();
                    (param.set)(&mut p, &v);
                    assert_eq!((param.get)(&p), Some(v), "{}", param.name);
                }
            }
        }
        let sample: Vec<&str> = group(Group::Sample).map(|p| p.name).collect();
        assert_eq!(
            sample,
            [
                "h_over_w",
                "width",
                "length",
                "tension",
                "youngs_modulus",
                "poisson"
            ]
        );
    }

    /// A stored job without a parameter reads it back at its default.
    #[test]
    fn json_or_default_fills_left_out_parameters() {
        let stored = serde_json::to_value(SampleParams::default()).unwrap();
        let mesh = Param::named("mesh").unwrap();
        assert_eq!(mesh.json_or_default(&stored), "random");
        let method = Param::named("method").unwrap();
        assert!(stored.get("method").is_none());
        assert_eq!(method.json_or_default(&stored), "quasistatic");
        let step = Param::named("time_step").unwrap();
        assert!(step.json_or_default(&stored).is_null());
    }

    /// `onset_probe` is left out of the id at its default (so every earlier
    /// id holds), in it otherwise, and refused outside (0, 10).
    #[test]
    fn onset_probe_is_in_the_id_only_when_set() {
        let p = SampleParams::default();
        assert_eq!(p.onset_probe, 1.06);
        assert!(serde_json::to_value(&p)
            .unwrap()
            .get("onset_probe")
            .is_none());
        let q = SampleParams {
            onset_probe: 1.2,
            ..p.clone()
        };
        q.validate().unwrap();
        let json = serde_json::to_value(&q).unwrap();
        assert_eq!(json["onset_probe"], 1.2);
        assert_eq!(serde_json::from_value::<SampleParams>(json).unwrap(), q);
        for bad in [0.0, 10.0, f64::NAN] {
            let e = SampleParams {
                onset_probe: bad,
                ..p.clone()
            }
            .validate()
            .unwrap_err();
            assert_eq!(e.name, "onset_probe");
        }
    }

    #[test]
    fn dynamic_keys_need_a_dynamic_method() {
        let p = SampleParams {
            damping: Some(0.1),
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "damping");
        let p = p.with_method(Method::Explicit);
        p.validate().unwrap();
        assert!(p.time_step.is_none(), "the explicit step stays a rule");
        let bad = SampleParams {
            twist_rate: Some(-1.0),
            ..p
        };
        assert_eq!(bad.validate().unwrap_err().name, "twist_rate");
    }
}
