//! The range checks of the validation, each naming the key and what it allows.

use super::*;

/// The condition names a scenario file accepts, comma-separated.
pub(super) fn condition_names() -> String {
    Condition::ALL
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks that `v` is finite.
pub(super) fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite {
            field: field.to_string(),
        })
    }
}

/// Checks that `v` is finite and within `lo..hi`.
pub(super) fn real(field: &str, v: f64, lo: Bound<f64>, hi: Bound<f64>) -> Result<(), ConfigError> {
    real_range(field, v, RealRange { lo, hi })
}

/// Checks that `v` is finite and within a range (the shared ones are in [`ranges`]).
pub(super) fn real_range(field: &str, v: f64, r: RealRange) -> Result<(), ConfigError> {
    finite(field, v)?;
    range_result(field, r.contains(v), || r.describe(), || fmt_num(v))
}

/// `Ok` when the value of `field` is `inside` its range, else [`ConfigError::OutOfRange`] with
/// the range (`allowed`) and the value (`got`) as the message shows them.
fn range_result(
    field: &str,
    inside: bool,
    allowed: impl FnOnce() -> String,
    got: impl FnOnce() -> String,
) -> Result<(), ConfigError> {
    if inside {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            allowed: allowed(),
            got: got(),
        })
    }
}

/// Checks the integer `v` against a range (the shared ones are in [`ranges`]).
pub(super) fn int_range(field: &str, v: u64, r: IntRange) -> Result<(), ConfigError> {
    range_result(field, r.contains(v), || r.describe(), || v.to_string())
}

/// Checks `lo < hi`, both finite and within [-90, 90] deg; `stem` is e.g. `actuator.alpha`.
pub(super) fn angle_bounds(stem: &str, lo: f64, hi: f64) -> Result<(), ConfigError> {
    let lo_field = format!("{stem}_min_deg");
    real_range(&lo_field, lo, QUARTER_TURN)?;
    real_range(&format!("{stem}_max_deg"), hi, QUARTER_TURN)?;
    if lo < hi {
        Ok(())
    } else {
        Err(ConfigError::InvertedBounds {
            field: lo_field,
            low: lo,
            high: hi,
        })
    }
}

/// Checks a condition list: non-empty (if `required`), no duplicates.
pub(super) fn conditions(
    field: &str,
    list: &[Condition],
    required: bool,
) -> Result<(), ConfigError> {
    if required && list.is_empty() {
        return Err(ConfigError::EmptyConditions {
            field: field.to_string(),
            allowed: condition_names(),
        });
    }
    for (i, c) in list.iter().enumerate() {
        if list[..i].contains(c) {
            return Err(ConfigError::DuplicateCondition {
                field: field.to_string(),
                name: c.name().to_string(),
            });
        }
    }
    Ok(())
}

/// The ranges of a state table's keys, in declaration order (the mass is [`MASS_RANGE`]).
pub(super) const STATE_KEYS: [(&str, Condition, RealRange); 6] = [
    (
        "h_m",
        Condition::H,
        RealRange::new(Included(0.0), Included(2e6)),
    ),
    ("lon_deg", Condition::Lon, HALF_TURN),
    (
        "lat_deg",
        Condition::Lat,
        RealRange::new(Excluded(-89.0), Excluded(89.0)),
    ),
    (
        "v_mps",
        Condition::V,
        RealRange::new(Excluded(0.0), Included(2e4)),
    ),
    ("gamma_deg", Condition::Gamma, QUARTER_TURN),
    ("chi_deg", Condition::Chi, HALF_TURN),
];

/// A mass, kg.
const MASS_RANGE: RealRange = RealRange::new(Excluded(0.0), Unbounded);
/// An angle in [-180, 180] deg.
const HALF_TURN: RealRange = RealRange::new(Included(-180.0), Included(180.0));
/// An angle in [-90, 90] deg.
const QUARTER_TURN: RealRange = RealRange::new(Included(-90.0), Included(90.0));

/// Checks a [`StateDeg`] at `prefix`, field by field in declaration order: each must be
/// finite, and those for which `used` holds (`None` is the mass) must be in range.
pub(super) fn state(
    prefix: &str,
    s: &StateDeg,
    used: impl Fn(Option<Condition>) -> bool,
) -> Result<(), ConfigError> {
    let values = s.terminal_fields().map(|(_, v)| v);
    let keys = STATE_KEYS.iter().map(|&(key, c, r)| (key, Some(c), r));
    let mass = ("m_kg", None, MASS_RANGE);
    for ((key, c, r), v) in keys.chain([mass]).zip(values.into_iter().chain([s.m_kg])) {
        let field = format!("{prefix}.{key}");
        if used(c) {
            real_range(&field, v, r)?;
        } else {
            finite(&field, v)?;
        }
    }
    Ok(())
}

/// Checks an actuator fault at `prefix` (e.g. `perturbation.alpha_fault`).
pub(super) fn fault(prefix: &str, f: &ActuatorFault) -> Result<(), ConfigError> {
    match *f {
        ActuatorFault::Loe { kc } => real_range(&format!("{prefix}.kc"), kc, ranges::KC),
        ActuatorFault::None
        | ActuatorFault::Float
        | ActuatorFault::LockInPlace
        | ActuatorFault::HardOverMax
        | ActuatorFault::HardOverMin => Ok(()),
    }
}
