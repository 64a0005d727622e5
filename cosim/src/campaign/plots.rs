//! The campaign's plots, under `plots/` of the merged folder: a scatter of two terminal
//! errors in units of their gate tolerances per pair of consecutive primary conditions (one
//! panel per mode, linear beside qp, the tolerance box drawn at +-1), the CDF of each
//! condition's |error| by mode (the tolerance a red line), and the deadline-miss probability
//! per due tick by mode with its Wilson interval.

use std::path::Path;

use crate::plot::distribution::{ScatterPanel, cdf_svg, proportion_svg, scatter_svg};
use shared_types::scenario::Scenario;

use super::CampaignError;
use super::row::{CONDITIONS, Row};
use super::stats::wilson;

/// The report unit of condition `k` of [`CONDITIONS`].
const UNITS: [&str; 6] = ["m", "deg", "deg", "m/s", "deg", "deg"];

/// The gate tolerance of condition `k`, report units.
fn tolerance(s: &Scenario, k: usize) -> f64 {
    let t = &s.guidance.tolerances;
    [t.h_m, t.lon_deg, t.lat_deg, t.v_mps, t.gamma_deg, t.chi_deg][k]
}

/// Draws every plot into `out/plots`; a plot without data is skipped (a warning).
pub fn draw(
    out: &Path,
    modes: &[String],
    rows: &[Row],
    base: &Scenario,
) -> Result<(), CampaignError> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir)
        .map_err(|e| CampaignError::Output(format!("cannot create {}: {e}", dir.display())))?;
    let by_mode: Vec<(&str, Vec<&Row>)> = modes
        .iter()
        .map(|m| (m.as_str(), rows.iter().filter(|r| &r.mode == m).collect()))
        .collect();
    let warn = |r: crate::plot::Result<()>| {
        if let Err(e) = r {
            eprintln!("cosim: campaign plot skipped: {e}");
        }
    };
    let primary: Vec<usize> = base
        .primary()
        .iter()
        .filter_map(|c| CONDITIONS.iter().position(|n| *n == c.name()))
        .collect();
    for pair in primary.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (ta, tb) = (tolerance(base, a), tolerance(base, b));
        let points: Vec<Vec<(f64, f64)>> = by_mode
            .iter()
            .map(|(_, rs)| {
                rs.iter()
                    .filter_map(|r| r.errors.map(|e| (e[a] / ta, e[b] / tb)))
                    .collect()
            })
            .collect();
        let panels: Vec<ScatterPanel> = by_mode
            .iter()
            .zip(&points)
            .map(|((m, _), p)| ScatterPanel {
                title: m,
                points: p,
                tolerance: Some((1.0, 1.0)),
            })
            .collect();
        let (ca, cb) = (CONDITIONS[a], CONDITIONS[b]);
        warn(scatter_svg(
            &dir.join(format!("scatter-{ca}-{cb}.svg")),
            &format!("terminal errors {ca} and {cb} in gate tolerances (box: met)"),
            (
                &format!("{ca} error / {ta} {}", UNITS[a]),
                &format!("{cb} error / {tb} {}", UNITS[b]),
            ),
            &panels,
        ));
    }
    for (k, c) in CONDITIONS.iter().enumerate() {
        let values: Vec<Vec<f64>> = by_mode
            .iter()
            .map(|(_, rs)| {
                rs.iter()
                    .filter_map(|r| r.errors.map(|e| e[k].abs()))
                    .collect()
            })
            .collect();
        let series: Vec<(&str, &[f64])> = by_mode
            .iter()
            .zip(&values)
            .map(|((m, _), v)| (*m, v.as_slice()))
            .collect();
        warn(cdf_svg(
            &dir.join(format!("cdf-{c}.svg")),
            &format!(
                "CDF of |{c} error| (tolerance {} {})",
                tolerance(base, k),
                UNITS[k]
            ),
            &format!("|{c} error| ({}), log scale", UNITS[k]),
            &series,
            true,
            Some(tolerance(base, k)),
        ));
    }
    let items: Vec<(&str, f64, f64, f64)> = by_mode
        .iter()
        .map(|(m, rs)| {
            let due = rs.iter().map(|r| r.counts[4]).sum();
            let miss = rs.iter().map(|r| r.counts[5]).sum();
            let w = wilson(miss, due);
            (*m, w.p, w.lo, w.hi)
        })
        .collect();
    warn(proportion_svg(
        &dir.join("miss-probability.svg"),
        "deadline-miss probability per due tick (95 % Wilson interval)",
        "P(miss)",
        &items,
    ));
    Ok(())
}
