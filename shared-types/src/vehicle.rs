//! The vehicle: Titan II GLV second stage with its payload (paper Fig. 4, docs/math.md §1).

use crate::constants::G0_MPS2;

/// Thrust and mass flow actually produced (or assumed) at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Propulsion {
    /// Thrust, N.
    pub thrust_n: f64,
    /// Mass flow, kg/s (positive: mass decreases).
    pub mdot_kgps: f64,
}

impl Propulsion {
    /// Engine off.
    pub const OFF: Propulsion = Propulsion {
        thrust_n: 0.0,
        mdot_kgps: 0.0,
    };

    /// The same engine at `k` times its thrust; the specific impulse stays, so the mass
    /// flow scales alike (paper eq. 31).
    pub fn scaled(&self, k: f64) -> Propulsion {
        Propulsion {
            thrust_n: self.thrust_n * k,
            mdot_kgps: self.mdot_kgps * k,
        }
    }
}

/// Vehicle data the equations of motion and the guidance need.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Nominal vacuum thrust, N.
    pub thrust_n: f64,
    /// Vacuum specific impulse, s.
    pub isp_s: f64,
    /// Mass with all propellant gone (structure plus payload), kg.
    pub burnout_mass_kg: f64,
}

impl Default for Vehicle {
    /// The Titan II stage 2 (LR-91) with the 3580 kg payload: 445 kN, 316 s,
    /// 2748.4 kg structure + 3580 kg payload.
    fn default() -> Self {
        Vehicle {
            thrust_n: 445_000.0,
            isp_s: 316.0,
            burnout_mass_kg: 2748.4 + 3580.0,
        }
    }
}

impl Vehicle {
    /// Nominal mass flow `T / (g0 Isp)`, kg/s.
    pub fn mdot_kgps(&self) -> f64 {
        self.thrust_n / (G0_MPS2 * self.isp_s)
    }

    /// Nominal propulsion.
    pub fn nominal(&self) -> Propulsion {
        Propulsion {
            thrust_n: self.thrust_n,
            mdot_kgps: self.mdot_kgps(),
        }
    }

    /// Time until burnout from mass `m_kg` at `k` times nominal thrust, s.
    pub fn time_to_burnout_s(&self, m_kg: f64, k: f64) -> f64 {
        (m_kg - self.burnout_mass_kg) / (self.mdot_kgps() * k)
    }
}
