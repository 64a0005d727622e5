//! The 3-DOF point-mass state and control vectors and their named components.

use nalgebra::{SVector, Vector2};

use crate::constants::R_EARTH_M;

/// Number of state components: `[r, lon, lat, V, gamma, chi, m]`.
pub const NX: usize = 7;
/// Number of control components: `[alpha, beta]`.
pub const NU: usize = 2;

/// State `x = [r_m, lon_rad, lat_rad, v_mps, gamma_rad, chi_rad, mass_kg]`.
pub type State = SVector<f64, NX>;
/// Control `u = [alpha_rad, beta_rad]`: thrust direction angles in the velocity frame.
pub type Control = Vector2<f64>;

/// Index of the radius (m) in a [`State`].
pub const R: usize = 0;
/// Index of the longitude (rad).
pub const LON: usize = 1;
/// Index of the latitude (rad).
pub const LAT: usize = 2;
/// Index of the speed (m/s).
pub const V: usize = 3;
/// Index of the flight-path angle (rad).
pub const GAMMA: usize = 4;
/// Index of the heading from east toward north (rad).
pub const CHI: usize = 5;
/// Index of the mass (kg).
pub const MASS: usize = 6;

/// The six terminal conditions a guidance can constrain (paper eq. 28): the position and
/// velocity components of the state, in state order. Mass is an outcome, not a condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Condition {
    /// Altitude (radius) at cut-off.
    H,
    /// Longitude at cut-off.
    Lon,
    /// Latitude at cut-off.
    Lat,
    /// Speed at cut-off.
    V,
    /// Flight-path angle at cut-off.
    Gamma,
    /// Heading at cut-off.
    Chi,
}

impl Condition {
    /// All six, in state order.
    pub const ALL: [Condition; 6] = [
        Condition::H,
        Condition::Lon,
        Condition::Lat,
        Condition::V,
        Condition::Gamma,
        Condition::Chi,
    ];

    /// Index of this condition in a [`State`].
    pub fn state_index(self) -> usize {
        self as usize
    }

    /// The name used in scenario files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Condition::H => "h",
            Condition::Lon => "lon",
            Condition::Lat => "lat",
            Condition::V => "V",
            Condition::Gamma => "gamma",
            Condition::Chi => "chi",
        }
    }

    /// Parses a scenario-file name (`h`, `lon`, `lat`, `V`, `gamma`, `chi`).
    pub fn from_name(s: &str) -> Option<Condition> {
        Condition::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// Written by name, as a scenario file lists it (reading goes through the scenario's list
/// readers, which name the key of an unknown name).
impl serde::Serialize for Condition {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Read by name, as [`Condition::name`] writes it (a record's verdict read back).
impl<'de> serde::Deserialize<'de> for Condition {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        Condition::from_name(&s).ok_or_else(|| {
            serde::de::Error::invalid_value(
                serde::de::Unexpected::Str(&s),
                &"h, lon, lat, V, gamma or chi",
            )
        })
    }
}

/// The name, as [`Condition::name`].
impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// The entries of `x` in state order, the angles in degrees.
fn in_degrees(x: &State) -> [f64; NX] {
    [
        x[R],
        x[LON].to_degrees(),
        x[LAT].to_degrees(),
        x[V],
        x[GAMMA].to_degrees(),
        x[CHI].to_degrees(),
        x[MASS],
    ]
}

terminal_struct! {
    /// A state given in the units people read: altitude above the spherical Earth, m; degrees
    /// (the heading from east toward north); m/s; kg.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct StateDeg {
        ..terminal,
        /// Mass, kg.
        pub m_kg: f64,
    }
}

impl StateDeg {
    /// Converts to the SI/radian state vector used by the equations of motion.
    pub fn to_state(&self) -> State {
        State::from([
            R_EARTH_M + self.h_m,
            self.lon_deg.to_radians(),
            self.lat_deg.to_radians(),
            self.v_mps,
            self.gamma_deg.to_radians(),
            self.chi_deg.to_radians(),
            self.m_kg,
        ])
    }

    /// Converts from the state vector.
    pub fn from_state(x: &State) -> StateDeg {
        let [r_m, lon_deg, lat_deg, v_mps, gamma_deg, chi_deg, m_kg] = in_degrees(x);
        StateDeg {
            h_m: r_m - R_EARTH_M,
            lon_deg,
            lat_deg,
            v_mps,
            gamma_deg,
            chi_deg,
            m_kg,
        }
    }
}

terminal_struct! {
    /// Signed terminal errors `achieved - target`, in report units.
    #[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
    pub struct TerminalErrors {
        ..terminal_errors,
        /// Mass error (achieved minus reference cut-off mass), kg.
        pub dm_kg: f64,
    }
}

impl TerminalErrors {
    /// Errors of `achieved` against `target` (both state vectors).
    #[allow(non_snake_case)]
    pub fn between(achieved: &State, target: &State) -> TerminalErrors {
        let d = in_degrees(&(achieved - target));
        TerminalErrors {
            dh_m: d[0],
            dlon_deg: d[1],
            dlat_deg: d[2],
            dV_mps: d[3],
            dgamma_deg: d[4],
            dchi_deg: d[5],
            dm_kg: d[6],
        }
    }

    /// The seven errors in the order of the state vector, mass last (`dh_m`, `dlon_deg`,
    /// `dlat_deg`, `dV_mps`, `dgamma_deg`, `dchi_deg`, `dm_kg`): the column order of the
    /// campaigns' `rows.csv`.
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.dh_m,
            self.dlon_deg,
            self.dlat_deg,
            self.dV_mps,
            self.dgamma_deg,
            self.dchi_deg,
            self.dm_kg,
        ]
    }

    /// The error of one condition, in report units.
    pub fn of(&self, c: Condition) -> f64 {
        match c {
            Condition::H => self.dh_m,
            Condition::Lon => self.dlon_deg,
            Condition::Lat => self.dlat_deg,
            Condition::V => self.dV_mps,
            Condition::Gamma => self.dgamma_deg,
            Condition::Chi => self.dchi_deg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_array_is_in_state_order_with_mass_last() {
        let e = TerminalErrors {
            dh_m: 1.0,
            dlon_deg: 2.0,
            dlat_deg: 3.0,
            dV_mps: 4.0,
            dgamma_deg: 5.0,
            dchi_deg: 6.0,
            dm_kg: 7.0,
        };
        assert_eq!(e.to_array(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        for (k, c) in Condition::ALL.into_iter().enumerate() {
            assert_eq!(e.of(c), e.to_array()[k], "{c}");
        }
    }
}
