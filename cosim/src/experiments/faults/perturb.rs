//! The perturbations the fault section flies its faults with, beside the fault alone on the
//! nominal vehicle: a thrust error over the whole burn, a loss of effectiveness of the other
//! axis from the fault time (a combined fault: the actuator model has one fault per axis, so
//! the effectiveness loss goes on the axis the fault leaves free), and a dispersed initial
//! state (the campaign's dispersion of `scenarios/campaigns/dispersed-1000.toml`, seeded).
//!
//! A thrust or effectiveness error is what the guidance corrects before the fault: where
//! that correction moved the faulty axis, the unguided flight (which corrected nothing) can
//! end nearer the target than any guided one, so those flights are judged against the best
//! achievable only (`docs/math.md §7`).

use shared_types::scenario::{ActuatorFault, Scenario};
use shared_types::state::StateDeg;

use crate::campaign::rng::Stream;

/// The thrust scales the faults are also flown with (over the whole burn).
pub const THRUST_SCALES: [f64; 2] = [0.97, 1.03];

/// The effectiveness of the other axis from the fault time, in the combined faults.
pub const OTHER_AXIS_KC: f64 = 0.9;

/// The seed of the dispersed initial states: `scenarios/campaigns/dispersed-1000.toml`'s, so
/// that draw `i` is that campaign's flight `i`'s initial state.
pub const DISPERSION_SEED: u64 = 20_261_217;

/// The initial-state dispersions, each a normal around the nominal initial state: the
/// campaign key (which names the draw's random stream) and the standard deviation.
const INITIAL_SD: [(&str, f64); 5] = [
    ("initial.h_m", 200.0),
    ("initial.v_mps", 5.0),
    ("initial.gamma_deg", 0.05),
    ("initial.chi_deg", 0.02),
    ("initial.m_kg", 50.0),
];

/// What a fault is flown with, beside the fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Perturbation {
    /// Nothing: the nominal vehicle from the nominal initial state (kT = 1).
    None,
    /// The thrust scale kT over the whole burn.
    Thrust(f64),
    /// The other axis follows with effectiveness kc from the fault time.
    OtherAxisKc(f64),
    /// The initial state of draw `i` of the dispersion ([`dispersed_initial`]).
    Dispersed(u64),
}

impl Perturbation {
    /// What the case id gets after the fault's own part: empty for [`Perturbation::None`]
    /// (the ids of the faults alone), `-kT-0.97`, `-kc-0.90`, `-dispersed-3`.
    pub fn id_suffix(&self) -> String {
        match self {
            Perturbation::None => String::new(),
            Perturbation::Thrust(k) => format!("-kT-{k:.2}"),
            Perturbation::OtherAxisKc(k) => format!("-kc-{k:.2}"),
            Perturbation::Dispersed(i) => format!("-dispersed-{i}"),
        }
    }

    /// The perturbation as the printed tables name it: `none`, `kT 0.97`, `kc 0.90 other`,
    /// `initial #3`.
    pub fn text(&self) -> String {
        match self {
            Perturbation::None => "none".to_string(),
            Perturbation::Thrust(k) => format!("kT {k:.2}"),
            Perturbation::OtherAxisKc(k) => format!("kc {k:.2} other"),
            Perturbation::Dispersed(i) => format!("initial #{i}"),
        }
    }

    /// The thrust scale flown.
    pub fn k_t(&self) -> f64 {
        match self {
            Perturbation::Thrust(k) => *k,
            _ => 1.0,
        }
    }

    /// The other axis's effectiveness, when it loses some.
    pub fn other_axis_kc(&self) -> Option<f64> {
        match self {
            Perturbation::OtherAxisKc(k) => Some(*k),
            _ => None,
        }
    }

    /// The dispersion draw of the initial state, when dispersed.
    pub fn dispersion_draw(&self) -> Option<u64> {
        match self {
            Perturbation::Dispersed(i) => Some(*i),
            _ => None,
        }
    }

    /// Whether the guided flight is also judged against the unguided one: only at kT = kc =
    /// 1, where the guidance has nothing to correct before the fault (a dispersed initial
    /// state gets its own reference, so it too starts on it).
    pub fn judged_against_unguided(&self) -> bool {
        matches!(self, Perturbation::None | Perturbation::Dispersed(_))
    }

    /// Puts the perturbation on a scenario whose fault is on axis `axis` (0 alpha, 1 beta);
    /// the thrust scale comes with the flags (`--kT`).
    pub fn apply(&self, s: &mut Scenario, axis: usize) {
        match *self {
            Perturbation::None | Perturbation::Thrust(_) => {}
            Perturbation::OtherAxisKc(kc) => {
                let other = ActuatorFault::Loe { kc };
                if axis == 0 {
                    s.perturbation.beta_fault = other;
                } else {
                    s.perturbation.alpha_fault = other;
                }
            }
            Perturbation::Dispersed(i) => s.initial = dispersed_initial(i),
        }
    }
}

/// Draw `i` of the dispersed initial state: altitude, speed, flight-path angle, heading and
/// mass each a normal around the nominal initial state (the first draw of the campaign's
/// random stream of that key for flight `i`, seed [`DISPERSION_SEED`]); longitude and
/// latitude nominal.
pub fn dispersed_initial(i: u64) -> StateDeg {
    let mut x = Scenario::default().initial;
    for (key, sd) in INITIAL_SD {
        let d = sd * Stream::new(DISPERSION_SEED, i, key).normal(0);
        match key {
            "initial.h_m" => x.h_m += d,
            "initial.v_mps" => x.v_mps += d,
            "initial.gamma_deg" => x.gamma_deg += d,
            "initial.chi_deg" => x.chi_deg += d,
            _ => x.m_kg += d,
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::spec::CampaignSpec;

    /// Draw `i` is flight `i` of `scenarios/campaigns/dispersed-1000.toml` (its initial
    /// state): the same seed, keys and spreads.
    #[test]
    fn a_dispersed_initial_state_is_the_campaigns_draw() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/campaigns");
        let spec = CampaignSpec::load(&dir.join("dispersed-1000.toml")).unwrap();
        for i in [0, 1, 7, 999] {
            assert_eq!(
                dispersed_initial(i),
                spec.draw(i).unwrap().scenario.initial,
                "draw {i}"
            );
        }
        assert_ne!(dispersed_initial(0), dispersed_initial(1));
    }

    #[test]
    fn a_combined_fault_puts_the_loss_of_effectiveness_on_the_other_axis() {
        let mut s = Scenario::default();
        s.perturbation.alpha_fault = ActuatorFault::LockInPlace;
        Perturbation::OtherAxisKc(0.9).apply(&mut s, 0);
        assert_eq!(s.perturbation.alpha_fault, ActuatorFault::LockInPlace);
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::Loe { kc: 0.9 });
        assert!(!Perturbation::OtherAxisKc(0.9).judged_against_unguided());
        assert!(!Perturbation::Thrust(0.97).judged_against_unguided());
        assert!(Perturbation::Dispersed(2).judged_against_unguided());
        assert_eq!(Perturbation::Thrust(1.03).id_suffix(), "-kT-1.03");
        assert_eq!(Perturbation::None.id_suffix(), "");
    }
}
