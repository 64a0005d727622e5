//! Tables read as written and then built: tagged tables (`kind` and the keys of that kind only) and
//! condition lists, whose errors name the key by its dotted path.

use super::*;

/// One key of a tagged table: its name, whether the table holds it, and the kind it
/// belongs to.
type KindKey = (&'static str, bool, &'static str);

/// Why a table as written could not be built; each names the key by its dotted path
/// (`prefix` is the table's path with a trailing `.`, empty when not known).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(super) enum TableError {
    /// A key of another kind than the one the table names (or defaults to).
    #[error(
        "{prefix}{key} does not apply to kind \"{kind}\"{why} (kind \"{kind}\" {own}; {key} belongs to kind \"{owner}\")"
    )]
    OtherKind {
        /// The table's dotted path with a trailing `.`.
        prefix: String,
        /// The key.
        key: &'static str,
        /// The kind the table has.
        kind: &'static str,
        /// `, the default when kind is left out`, or empty.
        why: &'static str,
        /// What the kind takes (`takes kind, kc` or `takes no key besides kind`).
        own: String,
        /// The kind the key belongs to.
        owner: &'static str,
    },
    /// A key the kind needs and the table lacks.
    #[error("{prefix}{key} is required when kind = \"{kind}\"")]
    Required {
        /// The table's dotted path with a trailing `.`.
        prefix: String,
        /// The key.
        key: &'static str,
        /// The kind that needs it.
        kind: &'static str,
    },
    /// A condition name that is none of [`Condition::ALL`].
    #[error("{key}: unknown condition `{name}`; allowed names are {allowed}")]
    UnknownCondition {
        /// The list's dotted path.
        key: String,
        /// The name as written.
        name: String,
        /// The allowed names.
        allowed: String,
    },
}

/// Checks that every key the table holds belongs to `kind`, naming the first one that does
/// not, with the keys `kind` takes and the kind the key belongs to. `prefix` is the table's
/// dotted path with a trailing `.` (empty when not known); `defaulted`: `kind` was left out.
fn own_keys(
    prefix: &str,
    kind: &'static str,
    defaulted: bool,
    keys: &[KindKey],
) -> Result<(), TableError> {
    let Some(&(key, _, owner)) = keys.iter().find(|&&(_, set, owner)| set && owner != kind) else {
        return Ok(());
    };
    let own: Vec<&str> = keys.iter().filter(|k| k.2 == kind).map(|k| k.0).collect();
    let own = if own.is_empty() {
        "takes no key besides kind".to_string()
    } else {
        format!("takes kind, {}", own.join(", "))
    };
    let why = if defaulted {
        ", the default when kind is left out"
    } else {
        ""
    };
    Err(TableError::OtherKind {
        prefix: prefix.to_owned(),
        key,
        kind,
        why,
        own,
        owner,
    })
}

/// The kind of a tagged table, as the file names it.
trait TableKind: Copy {
    /// The name the file gives the kind.
    fn name(self) -> &'static str;
}

/// The kind a tagged table names (`default` when it names none) and its name, once
/// [`own_keys`] has found each of `keys` set only for its own kind.
fn table_kind<K: TableKind>(
    prefix: &str,
    kind: Option<K>,
    default: K,
    keys: &[KindKey],
) -> Result<(K, &'static str), TableError> {
    let chosen = kind.unwrap_or(default);
    own_keys(prefix, chosen.name(), kind.is_none(), keys)?;
    Ok((chosen, chosen.name()))
}

/// The error for a key that `kind` needs and the table lacks.
fn required(prefix: &str, key: &'static str, kind: &'static str) -> TableError {
    TableError::Required {
        prefix: prefix.to_owned(),
        key,
        kind,
    }
}

/// The kinds of [`ActuatorFault`], as the file names them.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum FaultKind {
    None,
    Loe,
    Float,
    LockInPlace,
    HardOverMax,
    HardOverMin,
}

impl TableKind for FaultKind {
    fn name(self) -> &'static str {
        match self {
            FaultKind::None => "none",
            FaultKind::Loe => "loe",
            FaultKind::Float => "float",
            FaultKind::LockInPlace => "lock_in_place",
            FaultKind::HardOverMax => "hard_over_max",
            FaultKind::HardOverMin => "hard_over_min",
        }
    }
}

/// An actuator-fault table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFault {
    kind: Option<FaultKind>,
    kc: Option<f64>,
}

impl RawFault {
    /// The fault, or why not (`prefix` as in [`own_keys`]).
    fn build(self, prefix: &str) -> Result<ActuatorFault, TableError> {
        let keys = [("kc", self.kc.is_some(), "loe")];
        let (kind, name) = table_kind(prefix, self.kind, FaultKind::None, &keys)?;
        Ok(match kind {
            FaultKind::None => ActuatorFault::None,
            FaultKind::Loe => ActuatorFault::Loe {
                kc: self.kc.ok_or_else(|| required(prefix, "kc", name))?,
            },
            FaultKind::Float => ActuatorFault::Float,
            FaultKind::LockInPlace => ActuatorFault::LockInPlace,
            FaultKind::HardOverMax => ActuatorFault::HardOverMax,
            FaultKind::HardOverMin => ActuatorFault::HardOverMin,
        })
    }
}

/// The kinds of [`InitialGuess`], as the file names them.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum GuessKind {
    Reference,
    Constant,
}

impl TableKind for GuessKind {
    fn name(self) -> &'static str {
        match self {
            GuessKind::Reference => "reference",
            GuessKind::Constant => "constant",
        }
    }
}

/// An initial-guess table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGuess {
    kind: Option<GuessKind>,
    alpha_deg: Option<f64>,
    beta_deg: Option<f64>,
    tf_s: Option<f64>,
}

impl RawGuess {
    /// The guess, or why not (`prefix` as in [`own_keys`]).
    fn build(self, prefix: &str) -> Result<InitialGuess, TableError> {
        let keys = [
            ("alpha_deg", self.alpha_deg.is_some(), "constant"),
            ("beta_deg", self.beta_deg.is_some(), "constant"),
            ("tf_s", self.tf_s.is_some(), "constant"),
        ];
        let (kind, name) = table_kind(prefix, self.kind, GuessKind::Reference, &keys)?;
        Ok(match kind {
            GuessKind::Reference => InitialGuess::Reference,
            // Zero angles are the paper's Table 8 guess; the burn time has no natural value.
            GuessKind::Constant => InitialGuess::Constant {
                alpha_deg: self.alpha_deg.unwrap_or(0.0),
                beta_deg: self.beta_deg.unwrap_or(0.0),
                tf_s: self.tf_s.ok_or_else(|| required(prefix, "tf_s", name))?,
            },
        })
    }
}

/// A condition list as written: names.
#[derive(Deserialize)]
#[serde(transparent)]
struct RawConditions(Vec<String>);

impl RawConditions {
    /// The conditions, parsed once on load; an unknown name is an error naming `key` and the
    /// allowed names.
    fn build(self, key: &str) -> Result<Vec<Condition>, TableError> {
        self.0
            .iter()
            .map(|name| {
                Condition::from_name(name).ok_or_else(|| TableError::UnknownCondition {
                    key: key.to_owned(),
                    name: name.clone(),
                    allowed: condition_names(),
                })
            })
            .collect()
    }
}

/// The `Deserialize` of a type read through its table as written (`$raw`, whose `build`
/// checks the keys).
macro_rules! deserialize_through {
    ($($ty:ty = $raw:ty;)+) => {
        $(impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                <$raw>::deserialize(d)?.build("").map_err(de::Error::custom)
            }
        })+
    };
}

deserialize_through! {
    ActuatorFault = RawFault;
    InitialGuess = RawGuess;
}

/// `deserialize_with` readers of the keys whose errors name them by their dotted path: each
/// reads the value as written (`$raw`) and builds it with that path.
macro_rules! keyed_readers {
    ($($(#[$doc:meta])* fn $name:ident -> $ty:ty = $raw:ty, $key:literal;)+) => {
        $($(#[$doc])*
        pub(super) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
            <$raw>::deserialize(d)?.build($key).map_err(de::Error::custom)
        })+
    };
}

keyed_readers! {
    /// Reads `[perturbation.alpha_fault]`.
    fn alpha_fault -> ActuatorFault = RawFault, "perturbation.alpha_fault.";
    /// Reads `[perturbation.beta_fault]`.
    fn beta_fault -> ActuatorFault = RawFault, "perturbation.beta_fault.";
    /// Reads `[guidance.initial_guess]`.
    fn initial_guess -> InitialGuess = RawGuess, "guidance.initial_guess.";
    /// Reads `target.reference_conditions`.
    fn reference_conditions -> Vec<Condition> = RawConditions, "target.reference_conditions";
    /// Reads `guidance.primary`.
    fn primary_conditions -> Vec<Condition> = RawConditions, "guidance.primary";
    /// Reads `guidance.secondary`.
    fn secondary_conditions -> Vec<Condition> = RawConditions, "guidance.secondary";
}
