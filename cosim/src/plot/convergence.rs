//! The convergence of the reference generator (paper Figs. 9-10): the alpha profile of the
//! initial guess and of each correction, and the altitude each one flies.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    Iterate, PanelLayout, PlotError, ReferenceRecord, Result, Swatch, color, draw_err, draw_legend,
    finite_range, legend_height, padded, presented, time_panel, titled_picture,
};

/// Picture size, px.
const SIZE: (u32, u32) = (1400, 640);
/// Corrections drawn besides the initial guess and the converged one.
const FIRST_CORRECTIONS: usize = 4;

/// The iterates drawn: the initial guess, the first [`FIRST_CORRECTIONS`] corrections and the
/// last (converged) one, in order, each once.
fn chosen(iterates: &[Iterate]) -> Vec<&Iterate> {
    let n = iterates.len();
    iterates
        .iter()
        .enumerate()
        .filter(|(k, _)| *k <= FIRST_CORRECTIONS || *k + 1 == n)
        .map(|(_, it)| it)
        .collect()
}

/// Draws `reference`'s iteration into one SVG at `out`, ~1400x640 px, under `title`: left the
/// control angle alpha (deg) against time (s) of the initial guess, the first four
/// corrections and the converged one (lines through the flown samples, circles at the
/// Legendre-Gauss nodes); right the altitude (km) each flies, with the target altitude
/// dashed. The converged reference is drawn wide, grey and translucent over the others; labels
/// are "initial guess", "correction 1", ... with the altitude miss of each profile.
pub fn convergence_svg(out: &Path, reference: &ReferenceRecord, title: &str) -> Result<()> {
    let its = chosen(&reference.iterates);
    if its
        .iter()
        .all(|it| it.samples.is_empty() && it.nodes.is_empty())
    {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "reference has no iterate with samples or nodes".to_string(),
        });
    }
    let err = draw_err(out);
    let last = reference.iterates.len().saturating_sub(1);

    let (root, body) = titled_picture(out, SIZE, title, 30)?;
    let entries: Vec<(String, Swatch)> = its
        .iter()
        .enumerate()
        .map(|(pos, it)| {
            (
                iterate_label(reference, it, last),
                Swatch::Line(style_of(pos, it, last)),
            )
        })
        .chain(std::iter::once((
            format!("target altitude ({:.1} km)", reference.target.h_m / 1000.0),
            Swatch::Dashed(BLACK.mix(0.6).stroke_width(2)),
        )))
        .collect();
    let width = body.dim_in_pixel().0 as i32;
    let (legend, panels) = body.split_vertically(legend_height(&entries, width, 17, 28) + 6);
    draw_legend(&legend, &entries, 17, 28).map_err(&err)?;

    let t_max = finite_range(
        its.iter()
            .flat_map(|it| it.samples.iter().map(|s| s.t_s).chain([it.tf_s])),
    )
    .map_or(1.0, |(_, hi)| hi.max(1e-3));
    let halves = panels.split_evenly((1, 2));

    // Draw order: the others, then the converged one on top (wide, translucent).
    let mut order: Vec<(usize, &Iterate)> = its.iter().copied().enumerate().collect();
    order.sort_by_key(|(_, it)| it.correction == last && last > 0);
    let frame = Frame {
        out,
        its: &its,
        order: &order,
        last,
        x: (0.0, t_max * 1.02),
        target_km: reference.target.h_m / 1000.0,
    };

    let specs: [(&str, &str, SampleValue); 2] = [
        ("Control angle alpha", "alpha (deg)", |s| s.alpha_deg),
        ("Altitude flown", "altitude (km)", |s| s.h_m / 1000.0),
    ];
    for (panel, (area, (caption, y_desc, value))) in halves.iter().zip(specs).enumerate() {
        draw_panel(area, &frame, panel, caption, y_desc, value)?;
    }
    presented(&root, out)
}

/// The value a panel draws of a reference sample.
type SampleValue = fn(&super::ReferenceSample) -> f64;

/// What both panels of the convergence chart share.
struct Frame<'a> {
    out: &'a Path,
    /// The iterates drawn, in order.
    its: &'a [&'a Iterate],
    /// The iterates in draw order (position in `its`, iterate): the converged one last.
    order: &'a [(usize, &'a Iterate)],
    /// The correction number of the converged iterate.
    last: usize,
    /// The time axis, s.
    x: (f64, f64),
    /// The target altitude, km.
    target_km: f64,
}

/// The legend label of an iterate, with its altitude miss: "initial guess (dh 13231 m)",
/// "correction 2 (converged, dh 1.50 m)".
fn iterate_label(reference: &ReferenceRecord, it: &Iterate, last: usize) -> String {
    let name = match it.correction {
        0 => "initial guess".to_string(),
        k => format!("correction {k}"),
    };
    let miss = reference
        .convergence
        .iter()
        .find(|c| c.correction == it.correction)
        .map(|c| format!(", dh {}", miss_text(c.dh_m)))
        .unwrap_or_default();
    if it.correction == last && last > 0 {
        format!("{name} (converged{miss})")
    } else if miss.is_empty() {
        name
    } else {
        format!("{name} ({})", &miss[2..])
    }
}

/// Colours by position; the converged one is black, wide and translucent.
fn style_of(pos: usize, it: &Iterate, last: usize) -> ShapeStyle {
    if it.correction == last && last > 0 {
        BLACK.mix(0.45).stroke_width(6)
    } else {
        color(pos).stroke_width(2)
    }
}

/// The panels' sizes.
const LAYOUT: PanelLayout = PanelLayout {
    margin: 12,
    margin_right: 24,
    caption_px: 22,
    x_area: 48,
    y_area: 76,
    font: 15,
    x_labels: 10,
    y_labels: 8,
};

/// One panel: `value` of every iterate against time; the alpha panel (0) also marks the
/// nodes, the altitude panel (1) the target altitude.
fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    f: &Frame,
    panel: usize,
    caption: &str,
    y_desc: &str,
    value: SampleValue,
) -> Result<()> {
    let err = draw_err(f.out);
    let (x0, x1) = f.x;
    let node_values: Vec<(usize, Vec<(f64, f64)>)> = if panel == 0 {
        f.order
            .iter()
            .map(|(pos, it)| {
                (
                    *pos,
                    it.nodes.iter().map(|n| (n.t_s, n.alpha_deg)).collect(),
                )
            })
            .collect()
    } else {
        Vec::new()
    };
    let (lo, hi) = finite_range(
        f.order
            .iter()
            .flat_map(|(_, it)| it.samples.iter().map(value))
            .chain(node_values.iter().flat_map(|(_, v)| v.iter().map(|p| p.1)))
            .chain((panel == 1).then_some(f.target_km)),
    )
    .unwrap_or((0.0, 1.0));
    let (y0, y1) = padded(lo, hi, 0.06);
    let mut chart = time_panel(area, &LAYOUT, (caption, y_desc), f.x, (y0, y1), f.out)?;
    if panel == 1 && f.target_km.is_finite() {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, f.target_km), (x1, f.target_km)],
                7,
                5,
                BLACK.mix(0.6).stroke_width(2),
            ))
            .map_err(&err)?;
    }
    for (pos, it) in f.order {
        let pts: Vec<(f64, f64)> = it
            .samples
            .iter()
            .map(|s| (s.t_s, value(s)))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(pts, style_of(*pos, it, f.last)))
            .map_err(&err)?;
    }
    for (pos, nodes) in &node_values {
        let it = f.its[*pos];
        let converged = it.correction == f.last && f.last > 0;
        let c = if converged { BLACK } else { color(*pos) };
        chart
            .draw_series(nodes.iter().map(|&p| {
                Circle::new(
                    p,
                    if converged { 6 } else { 4 },
                    if converged {
                        c.filled()
                    } else {
                        c.stroke_width(2)
                    },
                )
            }))
            .map_err(&err)?;
    }
    Ok(())
}

/// An altitude miss in m, short: "13231 m", "1.50 m", "2.0e-6 m".
fn miss_text(dh_m: f64) -> String {
    let a = dh_m.abs();
    if a >= 100.0 {
        format!("{dh_m:.0} m")
    } else if a >= 0.01 {
        format!("{dh_m:.2} m")
    } else {
        format!("{dh_m:.1e} m")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::read::{
        ConvergenceRow, ReferenceNode, ReferenceSample, ReferenceTarget, read_reference,
    };
    use crate::plot::test_util::{svg_with, temp_dir};

    fn iterate(k: usize, gain: f64) -> Iterate {
        let tf = 46.0;
        Iterate {
            correction: k,
            tf_s: tf,
            nodes: (1..=10)
                .map(|j| {
                    let t = tf * j as f64 / 11.0;
                    ReferenceNode {
                        t_s: t,
                        alpha_deg: gain * (-40.0 + t),
                        beta_deg: 0.0,
                        alpha_rad: (gain * (-40.0 + t)).to_radians(),
                        beta_rad: 0.0,
                    }
                })
                .collect(),
            samples: (0..=92)
                .map(|j| {
                    let t = j as f64 * 0.5;
                    ReferenceSample {
                        t_s: t,
                        h_m: 118_640.0 + 600.0 * t * (1.0 + 0.3 * (1.0 - gain)),
                        alpha_deg: gain * (-40.0 + t),
                        beta_deg: 0.0,
                    }
                })
                .collect(),
        }
    }

    fn synthetic_reference(n: usize) -> ReferenceRecord {
        let gains = |k: usize| 1.0 - 0.5f64.powi(k as i32);
        ReferenceRecord {
            schema: 1,
            note: String::new(),
            target: ReferenceTarget {
                h_m: 144_000.0,
                lon_deg: 2.4,
                lat_deg: 2.04,
                V_mps: 6733.0,
                gamma_deg: 3.4,
                chi_deg: -0.1,
                m_kg: 10_800.0,
            },
            tf_s: 46.0,
            nodes: iterate(n - 1, gains(n - 1)).nodes,
            convergence: (0..n)
                .map(|k| ConvergenceRow {
                    correction: k,
                    dh_m: 13_231.0 * 0.02f64.powi(k as i32),
                    dlon_deg: 0.0,
                    dlat_deg: 0.0,
                    dV_mps: 0.0,
                    dgamma_deg: 0.0,
                    dchi_deg: 0.0,
                    tf_s: 46.0,
                })
                .collect(),
            iterates: (0..n).map(|k| iterate(k, gains(k))).collect(),
        }
    }

    #[test]
    fn renders_iterates_axes_and_legend() {
        let d = temp_dir("conv-svg");
        let out = d.join("convergence.svg");
        let r = synthetic_reference(8);
        let title = "Reference convergence from a zero guess";
        convergence_svg(&out, &r, title).unwrap();
        let svg = svg_with(
            &out,
            &[
                title,
                "time (s)",
                "alpha (deg)",
                "altitude (km)",
                "initial guess (dh 13231 m)",
                "correction 1",
                "correction 4",
                "correction 7 (converged",
                "target altitude (144.0 km)",
            ],
        );
        assert!(
            !svg.contains("correction 5"),
            "only the first 4 and the last"
        );
        assert_eq!(chosen(&r.iterates).len(), 6);
        assert_eq!(chosen(&r.iterates[..3]).len(), 3);
    }

    #[test]
    fn reference_without_iterates_is_no_data() {
        let d = temp_dir("conv-svg-err");
        let p = d.join("reference.json");
        std::fs::write(
            &p,
            r#"{"schema":1,"target":{"h_m":1,"lon_deg":0,"lat_deg":0,"V_mps":0,"gamma_deg":0,
                "chi_deg":0,"m_kg":0},"tf_s":1,"nodes":[],"convergence":[]}"#,
        )
        .unwrap();
        let r = read_reference(&p).unwrap();
        let out = d.join("c.svg");
        let e = convergence_svg(&out, &r, "t").unwrap_err();
        assert!(
            matches!(&e, PlotError::NoData { path, .. } if path == &out),
            "{e:?}"
        );
    }
}
