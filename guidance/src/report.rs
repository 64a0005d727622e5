//! The reference as a data file (`reference.json`) and as the paper's Table 8.

use shared_types::constants::R_EARTH_M;
use shared_types::records::{
    ConvergenceRow, Iterate, ReferenceNode, ReferenceRecord, ReferenceSample, ReferenceTarget,
};
use shared_types::state::{CHI, GAMMA, LAT, LON, R, State, StateDeg, V};
use shared_types::vehicle::Vehicle;

use crate::driver::Mission;
use crate::gauss::LgGrid;
use crate::reference::sample_trajectory;

/// A profile's nodes as `reference.json` lists them (time, angles in degrees).
fn nodes_json(p: &crate::profile::ControlProfile) -> Vec<ReferenceNode> {
    let times = LgGrid::new(p.u.len())
        .map(|g| p.node_times(&g))
        .unwrap_or_default();
    times
        .iter()
        .zip(&p.u)
        .map(|(&t, u)| ReferenceNode {
            t_s: t,
            alpha_deg: u[0].to_degrees(),
            beta_deg: u[1].to_degrees(),
            alpha_rad: u[0],
            beta_rad: u[1],
        })
        .collect()
}

/// `reference.json` of a mission; `vehicle` and `x0` fly the iterates for the plots.
pub fn reference_json(m: &Mission, vehicle: &Vehicle, x0: &State) -> ReferenceRecord {
    let d = StateDeg::from_state(&m.target);
    let p = &m.reference.profile;
    ReferenceRecord {
        schema: ReferenceRecord::SCHEMA,
        target: ReferenceTarget::from_deg(&d),
        tf_s: p.tf_s,
        nodes: nodes_json(p),
        convergence: m
            .reference
            .convergence
            .iter()
            .enumerate()
            .map(|(k, r)| ConvergenceRow {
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
            .map(|(k, r)| Iterate {
                correction: k,
                tf_s: r.tf_s,
                nodes: nodes_json(&r.profile),
                samples: sample_trajectory(vehicle, x0, &r.profile, 0.05, 10)
                    .unwrap_or_default()
                    .into_iter()
                    .map(|(t, x, u)| ReferenceSample {
                        t_s: t,
                        h_m: x[R] - R_EARTH_M,
                        alpha_deg: u[0].to_degrees(),
                        beta_deg: u[1].to_degrees(),
                    })
                    .collect(),
            })
            .collect(),
        note: "The paper's Table 3 terminal state is not reachable by the stated vehicle \
               (docs/math.md §1): the target is the end state of the minimum-effort profile \
               that meets Table 3's altitude, latitude, speed, flight-path angle and heading \
               with free burn time and free longitude, computed here from a zero control guess."
            .to_string(),
    }
}

/// The convergence table in the paper's Table 8 layout, as text.
pub fn convergence_table(r: &ReferenceRecord) -> String {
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
