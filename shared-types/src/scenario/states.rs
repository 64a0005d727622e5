//! The state tables `[initial]`, `[target.reference_state]` and `[target.target]`, read key by key with
//! the paper's Table 3 values as defaults.

use super::*;

/// The paper's Table 3 initial state: the default of `[initial]`, key by key (and the
/// tests' realistic starting point).
pub const NOMINAL_INITIAL: StateDeg = StateDeg {
    h_m: 118_640.0,
    lon_deg: -0.00043,
    lat_deg: 2.044,
    v_mps: 5418.45,
    gamma_deg: 9.4767,
    chi_deg: -0.036473,
    m_kg: 17_428.82,
};

/// The paper's Table 3 terminal state: the default of `[target.reference_state]` and of an
/// explicit `[target.target]`, key by key.
pub(super) const NOMINAL_TARGET: StateDeg = StateDeg {
    h_m: 144_000.0,
    lon_deg: 1.9858,
    lat_deg: 2.0379,
    v_mps: 6733.0,
    gamma_deg: 3.3968,
    chi_deg: -0.107,
    m_kg: 10_900.0,
};

/// A state table as written, any key left out ([`StateDeg`] itself needs all seven, as the
/// messages between the processes must).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialState {
    h_m: Option<f64>,
    lon_deg: Option<f64>,
    lat_deg: Option<f64>,
    v_mps: Option<f64>,
    gamma_deg: Option<f64>,
    chi_deg: Option<f64>,
    m_kg: Option<f64>,
}

impl PartialState {
    /// The state, each key left out taken from `d`.
    fn or(self, d: StateDeg) -> StateDeg {
        StateDeg {
            h_m: self.h_m.unwrap_or(d.h_m),
            lon_deg: self.lon_deg.unwrap_or(d.lon_deg),
            lat_deg: self.lat_deg.unwrap_or(d.lat_deg),
            v_mps: self.v_mps.unwrap_or(d.v_mps),
            gamma_deg: self.gamma_deg.unwrap_or(d.gamma_deg),
            chi_deg: self.chi_deg.unwrap_or(d.chi_deg),
            m_kg: self.m_kg.unwrap_or(d.m_kg),
        }
    }
}

/// Reads `[initial]`, defaults from [`NOMINAL_INITIAL`].
pub(super) fn initial_state<'de, D: Deserializer<'de>>(d: D) -> Result<StateDeg, D::Error> {
    Ok(PartialState::deserialize(d)?.or(NOMINAL_INITIAL))
}

/// Reads `[target.reference_state]`, defaults from [`NOMINAL_TARGET`].
pub(super) fn reference_state<'de, D: Deserializer<'de>>(d: D) -> Result<StateDeg, D::Error> {
    Ok(PartialState::deserialize(d)?.or(NOMINAL_TARGET))
}

/// Reads `[target.target]`, defaults from [`NOMINAL_TARGET`].
pub(super) fn explicit_target<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<StateDeg>, D::Error> {
    Ok(Option::<PartialState>::deserialize(d)?.map(|p| p.or(NOMINAL_TARGET)))
}
