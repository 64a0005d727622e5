//! The reference as a data file (`reference.json`) and as the paper's Table 8.

use serde::Serialize;
use shared_types::constants::R_EARTH_M;
use shared_types::state::{CHI, GAMMA, LAT, LON, R, State, StateDeg, V};
use shared_types::vehicle::Vehicle;

use crate::driver::Mission;
use crate::gauss::LgGrid;
use crate::reference::sample_trajectory;

/// The target in report units.
#[derive(Debug, Clone, Serialize)]
#[allow(non_snake_case)]
pub struct TargetJson {
    /// Altitude, m.
    pub h_m: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Latitude, deg.
    pub lat_deg: f64,
    /// Speed, m/s.
    pub V_mps: f64,
    /// Flight-path angle, deg.
    pub gamma_deg: f64,
    /// Heading, deg.
    pub chi_deg: f64,
    /// Planned cut-off mass, kg.
    pub m_kg: f64,
}

/// One node of the reference profile.
#[derive(Debug, Clone, Serialize)]
pub struct NodeJson {
    /// Node time, s.
    pub t_s: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
}

/// One convergence row: signed errors `achieved - target` after a correction.
#[derive(Debug, Clone, Serialize)]
#[allow(non_snake_case)]
pub struct ConvergenceJson {
    /// Correction index (0 = the initial guess).
    pub correction: usize,
    /// Altitude error, m.
    pub dh_m: f64,
    /// Longitude error, deg.
    pub dlon_deg: f64,
    /// Latitude error, deg.
    pub dlat_deg: f64,
    /// Speed error, m/s.
    pub dV_mps: f64,
    /// Flight-path angle error, deg.
    pub dgamma_deg: f64,
    /// Heading error, deg.
    pub dchi_deg: f64,
    /// Cut-off of the profile, s.
    pub tf_s: f64,
}

/// One sample of an iterate's predicted trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct SampleJson {
    /// Time, s.
    pub t_s: f64,
    /// Altitude, m.
    pub h_m: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
}

/// A profile of the reference generator's iteration (the guess, then each correction).
#[derive(Debug, Clone, Serialize)]
pub struct IterateJson {
    /// Correction index (0 = the initial guess).
    pub correction: usize,
    /// Cut-off, s.
    pub tf_s: f64,
    /// Node values.
    pub nodes: Vec<NodeJson>,
    /// The trajectory it flies from the initial state (nominal thrust), every 0.5 s.
    pub samples: Vec<SampleJson>,
}

/// `reference.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceJson {
    /// The nominal target (the reference's end state).
    pub target: TargetJson,
    /// Reference cut-off, s.
    pub tf_s: f64,
    /// The reference profile's nodes.
    pub nodes: Vec<NodeJson>,
    /// Convergence from the initial guess (paper Table 8 form).
    pub convergence: Vec<ConvergenceJson>,
    /// The profiles of the iteration and the altitude they fly (paper Figs. 9-10).
    pub iterates: Vec<IterateJson>,
    /// Why the reference is computed, not taken from the paper.
    pub note: String,
}

fn nodes_json(p: &crate::profile::ControlProfile) -> Vec<NodeJson> {
    let times = LgGrid::new(p.u.len())
        .map(|g| p.node_times(&g))
        .unwrap_or_default();
    times
        .iter()
        .zip(&p.u)
        .map(|(&t, u)| NodeJson {
            t_s: t,
            alpha_deg: u[0].to_degrees(),
            beta_deg: u[1].to_degrees(),
        })
        .collect()
}

/// The data file of a mission; `vehicle` and `x0` fly the iterates for the plots.
pub fn reference_json(m: &Mission, vehicle: &Vehicle, x0: &State) -> ReferenceJson {
    let d = StateDeg::from_state(&m.target);
    let p = &m.reference.profile;
    let times = LgGrid::new(p.u.len())
        .map(|g| p.node_times(&g))
        .unwrap_or_default();
    ReferenceJson {
        target: TargetJson {
            h_m: d.h_m,
            lon_deg: d.lon_deg,
            lat_deg: d.lat_deg,
            V_mps: d.v_mps,
            gamma_deg: d.gamma_deg,
            chi_deg: d.chi_deg,
            m_kg: d.m_kg,
        },
        tf_s: p.tf_s,
        nodes: times
            .iter()
            .zip(&p.u)
            .map(|(&t, u)| NodeJson {
                t_s: t,
                alpha_deg: u[0].to_degrees(),
                beta_deg: u[1].to_degrees(),
            })
            .collect(),
        convergence: m
            .reference
            .convergence
            .iter()
            .enumerate()
            .map(|(k, r)| ConvergenceJson {
                correction: k,
                dh_m: r.error[R],
                dlon_deg: r.error[LON].to_degrees(),
                dlat_deg: r.error[LAT].to_degrees(),
                dV_mps: r.error[V],
                dgamma_deg: r.error[GAMMA].to_degrees(),
                dchi_deg: r.error[CHI].to_degrees(),
                tf_s: r.tf_s,
            })
            .collect(),
        iterates: m
            .reference
            .convergence
            .iter()
            .enumerate()
            .map(|(k, r)| IterateJson {
                correction: k,
                tf_s: r.tf_s,
                nodes: nodes_json(&r.profile),
                samples: sample_trajectory(vehicle, x0, &r.profile, 0.05, 10)
                    .unwrap_or_default()
                    .into_iter()
                    .map(|(t, x, u)| SampleJson {
                        t_s: t,
                        h_m: x[R] - R_EARTH_M,
                        alpha_deg: u[0].to_degrees(),
                        beta_deg: u[1].to_degrees(),
                    })
                    .collect(),
            })
            .collect(),
        note: "The paper's Table 3 terminal state is not reachable by the stated vehicle \
               (design-math 6.1): the target is the end state of the minimum-effort profile \
               that meets Table 3's altitude, latitude, speed, flight-path angle and heading \
               with free burn time and free longitude, computed here from a zero control guess."
            .to_string(),
    }
}

/// The convergence table in the paper's Table 8 layout, as text.
pub fn convergence_table(r: &ReferenceJson) -> String {
    let mut s = String::new();
    s.push_str("Nominal reference (computed; Table 3's terminal state is unreachable, see note)\n");
    s.push_str(&format!(
        "  target: h {:.3} m, lon {:.6} deg, lat {:.6} deg, V {:.4} m/s, gamma {:.6} deg, chi {:.6} deg\n",
        r.target.h_m, r.target.lon_deg, r.target.lat_deg, r.target.V_mps, r.target.gamma_deg, r.target.chi_deg
    ));
    s.push_str(&format!(
        "  cut-off {:.4} s, cut-off mass {:.2} kg\n\n",
        r.tf_s, r.target.m_kg
    ));
    s.push_str("Convergence from a zero control guess (paper Table 8 form, signed errors)\n");
    s.push_str(&format!(
        "{:<16} {:>14} {:>13} {:>13} {:>12} {:>13} {:>13} {:>9}\n",
        "profile",
        "dh (m)",
        "dlon (deg)",
        "dlat (deg)",
        "dV (m/s)",
        "dgamma (deg)",
        "dchi (deg)",
        "tf (s)"
    ));
    for c in &r.convergence {
        let name = match c.correction {
            0 => "initial guess".to_string(),
            k => format!("correction {k}"),
        };
        s.push_str(&format!(
            "{:<16} {:>14.6} {:>13.4e} {:>13.4e} {:>12.6} {:>13.4e} {:>13.4e} {:>9.4}\n",
            name, c.dh_m, c.dlon_deg, c.dlat_deg, c.dV_mps, c.dgamma_deg, c.dchi_deg, c.tf_s
        ));
    }
    s
}
