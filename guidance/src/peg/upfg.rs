//! One pass of UPFG (Brand, Brown and Higgins 1973, blocks 3-6, single constant-thrust
//! stage): time to go from the velocity to be gained, the thrust integrals, the
//! linear-tangent law, gravity over the burn, and the new velocity to be gained.

use nalgebra::Vector3;

use super::gravity::Gravity;
use super::integrals::ThrustIntegrals;
use super::steering::{Turning, turning};
use super::target::Aim;

/// The burn as PEG knows it now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Burn {
    /// Exhaust speed `g0 Isp`, m/s.
    pub ve_mps: f64,
    /// Thrust acceleration now (the thrust estimate over the mass), m/s^2.
    pub accel_mps2: f64,
    /// Longest burn the propellant allows, s.
    pub max_s: f64,
}

impl Burn {
    /// `tau = ve / a`: the time the whole current mass would take to burn, s.
    pub fn tau_s(&self) -> f64 {
        self.ve_mps / self.accel_mps2
    }
}

/// What UPFG carries from one pass to the next ("previous" in the report's block
/// diagrams).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Memory {
    /// Time to go, s.
    pub tgo_s: f64,
    /// Velocity to be gained by thrust, m/s.
    pub vgo: Vector3<f64>,
    /// Position gravity adds over the burn, m.
    pub rgrav: Vector3<f64>,
    /// Position the small-angle thrust integrals leave out, m.
    pub rbias: Vector3<f64>,
    /// Desired cut-off position, m.
    pub rd: Vector3<f64>,
}

impl Memory {
    /// A first guess at `(r, v)` (UPFG's initialisation block, without a prior burn): the
    /// cut-off in the target plane where the state would drift to, gravity at its present
    /// value over the burn the speed difference needs, no bias. The passes refine it.
    pub fn initial(
        r: &Vector3<f64>,
        v: &Vector3<f64>,
        burn: &Burn,
        target: &impl Aim,
        gravity: &Gravity,
    ) -> Memory {
        let (_, vd0) = target.desired(r);
        let l0 = (vd0 - v).norm();
        let tgo = ThrustIntegrals::burn_time(burn.ve_mps, burn.tau_s(), l0).min(burn.max_s);
        let g = gravity.at(r);
        let rgrav = g * (0.5 * tgo * tgo);
        let vgrav = g * tgo;
        // Thrust adds about half its velocity times the burn to the position.
        let rp = r + v * tgo + rgrav + (vd0 - v - vgrav) * (0.5 * tgo);
        let (rd, vd) = target.desired(&rp);
        Memory {
            tgo_s: tgo,
            vgo: vd - v - vgrav,
            rgrav,
            rbias: Vector3::zeros(),
            rd,
        }
    }
}

/// The outcome of one pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// The memory for the next pass (its `tgo_s` is this pass's time to go).
    pub memory: Memory,
    /// The steering law and its thrust integrals.
    pub turning: Turning,
    /// The burn's thrust integrals.
    pub integrals: ThrustIntegrals,
}

/// One UPFG pass at time `t_s`, position `r`, velocity `v`, from the memory `mem`:
///
/// * block 3, time to go: `L = |vgo|`, `tgo = tau (1 - exp(-L / ve))` (at most the burn the
///   propellant allows), and the integrals `L, J, S, Q, P, H` of that burn;
/// * block 5, position to gain: `rgrav` rescaled by `(tgo / tgo_prev)²`,
///   `rgo = rd - (r + v tgo + rgrav)`; its downrange component `iz` ([`Aim::downrange`], `unit(rd x iy)`) is free
///   and chosen so that `lambda . rgo = S`; plus `rbias`;
/// * the turning-rate block ([`turning`]): `lambda`, `lambda_dot`, `vthrust`, `rthrust`;
/// * gravity over the burn ([`Gravity::integrals`]);
/// * block 6, velocity to be gained: `rp = r + v tgo + rgrav + rthrust`, the desired state
///   at `rp` ([`Aim::desired`]), `vgo = vd - v - vgrav + vbias`.
///
/// `None` when the law is undefined there (no velocity left to gain, a burn past the
/// propellant, a velocity to gain normal to the downrange axis).
pub fn pass(
    t_s: f64,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
    mem: &Memory,
    burn: &Burn,
    target: &impl Aim,
    gravity: &Gravity,
) -> Option<Pass> {
    let tau = burn.tau_s();
    let tgo = ThrustIntegrals::burn_time(burn.ve_mps, tau, mem.vgo.norm()).min(burn.max_s);
    let k = ThrustIntegrals::of_burn(burn.ve_mps, tau, tgo);
    if !(tgo > 0.0 && k.is_usable()) {
        return None;
    }
    let rgrav = if mem.tgo_s > 0.0 {
        mem.rgrav * (tgo / mem.tgo_s).powi(2)
    } else {
        mem.rgrav
    };
    let rgo = mem.rd - (r + v * tgo + rgrav);
    let iz = target.downrange(&mem.rd)?;
    let lambda = mem.vgo.try_normalize(0.0)?;
    let rgo_xy = rgo - iz * iz.dot(&rgo);
    let lambda_z = lambda.dot(&iz);
    if lambda_z.abs() < 1e-6 {
        return None;
    }
    let rgo = rgo_xy + iz * ((k.s - lambda.dot(&rgo_xy)) / lambda_z) + mem.rbias;
    let turn = turning(t_s, &mem.vgo, &rgo, &k)?;
    let grav = gravity.integrals(r, v, &turn.rthrust, &turn.vthrust, tgo);
    let rp = r + v * tgo + grav.rgrav + turn.rthrust;
    let (rd, vd) = target.desired(&rp);
    let memory = Memory {
        tgo_s: tgo,
        vgo: vd - v - grav.vgrav + turn.vbias,
        rgrav: grav.rgrav,
        rbias: turn.rbias,
        rd,
    };
    let finite = |w: &Vector3<f64>| w.iter().all(|c| c.is_finite());
    (finite(&memory.vgo) && finite(&memory.rd) && finite(&memory.rgrav)).then_some(Pass {
        memory,
        turning: turn,
        integrals: k,
    })
}
