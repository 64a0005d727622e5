//! Why a scenario was rejected.

/// Why a scenario was rejected.
///
/// Every variant names the offending key by its dotted TOML path (`guidance.nodes`,
/// `perturbation.alpha_fault.kc`, ...) and, where a range applies, what is allowed: real
/// ranges are written as intervals (`(0, 1e8]`: above 0, at most 1e8) or as `> 0` / `>= 0`,
/// integer ranges as `integer in [2, 64]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A value outside its allowed range.
    #[error("{field} = {got} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Dotted TOML path of the key.
        field: String,
        /// The allowed range, human-readable.
        allowed: String,
        /// The value found.
        got: String,
    },
    /// A NaN or infinite number.
    #[error("{field} must be a finite number, not NaN or infinity")]
    NotFinite {
        /// Dotted TOML path of the key.
        field: String,
    },
    /// A lower bound not strictly below its upper bound.
    #[error(
        "inverted bounds at {field}: the lower bound {low} must be less than the upper bound {high}"
    )]
    InvertedBounds {
        /// Dotted TOML path of the lower-bound key (the upper one is its `_max` sibling).
        field: String,
        /// The lower bound found.
        low: f64,
        /// The upper bound found.
        high: f64,
    },
    /// A condition listed twice in one list.
    #[error("{field}: condition `{name}` is listed more than once")]
    DuplicateCondition {
        /// Dotted TOML path of the list.
        field: String,
        /// The repeated name.
        name: String,
    },
    /// A condition list that must not be empty.
    #[error("{field} must list at least one condition out of {allowed}")]
    EmptyConditions {
        /// Dotted TOML path of the list.
        field: String,
        /// The allowed names.
        allowed: String,
    },
    /// A condition that is both primary and secondary.
    #[error(
        "condition `{name}` is listed in both guidance.primary and guidance.secondary; keep it in one"
    )]
    ConditionOverlap {
        /// The name listed in both.
        name: String,
    },
    /// A key that is required by the value of another one.
    #[error("{field} is required {reason}")]
    Missing {
        /// Dotted TOML path of the missing key or table.
        field: String,
        /// Why it is required (e.g. `when target.compute_reference = false`).
        reason: String,
    },
    /// TOML syntax error, unknown key or wrong value type. `message` names the key by its
    /// dotted path, what it takes (the allowed range, the keys of its table or the names it
    /// accepts), what to do and the line; for a syntax error it is toml's own, which shows
    /// the line.
    #[error("invalid scenario TOML: {message}")]
    Parse {
        /// The parser's message.
        message: String,
    },
    /// The scenario file could not be read.
    #[error("cannot read scenario file {path}: {message}")]
    Io {
        /// The file path.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

impl ConfigError {
    /// The dotted TOML path of the offending key, when the error names one key.
    ///
    /// `None` for [`ConfigError::Parse`] and [`ConfigError::Io`]; `guidance.primary` for
    /// [`ConfigError::ConditionOverlap`].
    pub fn field(&self) -> Option<&str> {
        match self {
            ConfigError::OutOfRange { field, .. }
            | ConfigError::NotFinite { field }
            | ConfigError::InvertedBounds { field, .. }
            | ConfigError::DuplicateCondition { field, .. }
            | ConfigError::EmptyConditions { field, .. }
            | ConfigError::Missing { field, .. } => Some(field),
            ConfigError::ConditionOverlap { .. } => Some("guidance.primary"),
            ConfigError::Parse { .. } | ConfigError::Io { .. } => None,
        }
    }
}
