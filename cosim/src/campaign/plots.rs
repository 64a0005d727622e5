//! The campaign's plots, under `plots/` of the merged folder: a scatter of two terminal
//! errors in units of their gate tolerances per pair of consecutive primary conditions (one
//! panel per mode, linear beside qp, the tolerance box drawn at +-1), the CDF of each
//! condition's |error| by mode (the tolerance a red line), and the deadline-miss probability
//! per due tick by mode with its Wilson interval. Above [`super::results::PLOT_FLIGHTS`]
//! flights the scatters and CDFs show one flight in `stride` (their titles say so), so the
//! plots stay bounded; the miss probability is always over every flight.

use std::path::Path;

use crate::plot::distribution::{ScatterPanel, cdf_svg, proportion_svg, scatter_svg};
use shared_types::scenario::Scenario;

use super::CampaignError;
use super::row::CONDITIONS;
use super::stats::wilson;

/// The report unit of condition `k` of [`CONDITIONS`].
const UNITS: [&str; 6] = ["m", "deg", "deg", "m/s", "deg", "deg"];

/// The gate tolerance of condition `k`, report units.
fn tolerance(s: &Scenario, k: usize) -> f64 {
    let t = &s.guidance.tolerances;
    [t.h_m, t.lon_deg, t.lat_deg, t.v_mps, t.gamma_deg, t.chi_deg][k]
}

/// What the plots show, per mode in the campaign's mode order.
pub struct PlotData<'a> {
    /// The modes.
    pub modes: &'a [String],
    /// Terminal errors ([`super::row::ERRORS`] order) of the plotted flights.
    pub errors: Vec<&'a [[f64; 7]]>,
    /// Flights with terminal errors (all of them, plotted or not).
    pub with_errors: Vec<u64>,
    /// Deadline misses and due ticks over all flights.
    pub misses: Vec<(u64, u64)>,
    /// The plotted flights are those whose index is a multiple of this (1: every flight).
    pub stride: u64,
}

impl PlotData<'_> {
    /// What a title adds when not every flight is plotted.
    fn sampled(&self) -> String {
        if self.stride == 1 {
            return String::new();
        }
        let plotted: usize = self.errors.iter().map(|e| e.len()).sum();
        let all: u64 = self.with_errors.iter().sum();
        format!(
            "; 1 flight in {} (index a multiple of {}): {plotted} of {all}",
            self.stride, self.stride
        )
    }
}

/// Draws every plot into `out/plots`; a plot without data is skipped (a warning).
pub fn draw(out: &Path, data: &PlotData, base: &Scenario) -> Result<(), CampaignError> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir)
        .map_err(|e| CampaignError::Output(format!("cannot create {}: {e}", dir.display())))?;
    let warn = |r: crate::plot::Result<()>| {
        if let Err(e) = r {
            eprintln!("cosim: campaign plot skipped: {e}");
        }
    };
    let sampled = data.sampled();
    let primary: Vec<usize> = base
        .primary()
        .iter()
        .filter_map(|c| CONDITIONS.iter().position(|n| *n == c.name()))
        .collect();
    for pair in primary.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (ta, tb) = (tolerance(base, a), tolerance(base, b));
        let points: Vec<Vec<(f64, f64)>> = data
            .errors
            .iter()
            .map(|es| es.iter().map(|e| (e[a] / ta, e[b] / tb)).collect())
            .collect();
        let panels: Vec<ScatterPanel> = data
            .modes
            .iter()
            .zip(&points)
            .map(|(m, p)| ScatterPanel {
                title: m,
                points: p,
                tolerance: Some((1.0, 1.0)),
            })
            .collect();
        let (ca, cb) = (CONDITIONS[a], CONDITIONS[b]);
        warn(scatter_svg(
            &dir.join(format!("scatter-{ca}-{cb}.svg")),
            &format!("terminal errors {ca} and {cb} in gate tolerances (box: met){sampled}"),
            (
                &format!("{ca} error / {ta} {}", UNITS[a]),
                &format!("{cb} error / {tb} {}", UNITS[b]),
            ),
            &panels,
        ));
    }
    for (k, c) in CONDITIONS.iter().enumerate() {
        let values: Vec<Vec<f64>> = data
            .errors
            .iter()
            .map(|es| es.iter().map(|e| e[k].abs()).collect())
            .collect();
        let series: Vec<(&str, &[f64])> = data
            .modes
            .iter()
            .zip(&values)
            .map(|(m, v)| (m.as_str(), v.as_slice()))
            .collect();
        warn(cdf_svg(
            &dir.join(format!("cdf-{c}.svg")),
            &format!(
                "CDF of |{c} error| (tolerance {} {}){sampled}",
                tolerance(base, k),
                UNITS[k]
            ),
            &format!("|{c} error| ({}), log scale", UNITS[k]),
            &series,
            true,
            Some(tolerance(base, k)),
        ));
    }
    let items: Vec<(&str, f64, f64, f64)> = data
        .modes
        .iter()
        .zip(&data.misses)
        .map(|(m, &(miss, due))| {
            let w = wilson(miss, due);
            (m.as_str(), w.p, w.lo, w.hi)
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
