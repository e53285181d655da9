//! The declarative part of a parameter's item: [`Spec`] (unit, help,
//! domain, where it is set and grouped, its checks), the [`Domain`] of its
//! values and their [`Value`], and the [`Field`] kinds a parameter's type
//! can be. Pure data and its arithmetic; the table is in `params`.

use super::SampleParams;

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
    /// Read by `method = "continuum"` (the strip: its geometry, material and
    /// tension). The others must stay at their defaults there: the strip
    /// has no mesh, solver or twist protocol, and a setting it would ignore
    /// is refused rather than dropped.
    pub continuum: bool,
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
        continuum: false,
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
