//! The trajectory panels (paper Figs. 6-8): states and control angles against time, one line
//! per flight.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use shared_types::records::TrajectoryRow;

use super::{
    PanelLayout, PlotError, Result, Swatch, Trajectory, color, draw_err, draw_legend, finite_range,
    legend_height, padded, presented, simplify, time_panel, titled_picture,
};

/// Picture size, px.
const SIZE: (u32, u32) = (1400, 1000);
/// How far (px) a simplified line may stray from the data.
const TOL_PX: f64 = 0.1;

/// Line width of series `i` of `n`: earlier series are drawn wider (and underneath), so a
/// series that coincides with a later one (the unguided flight flies the nominal controls)
/// still shows as a border around it.
fn line_width(i: usize, n: usize) -> u32 {
    (2 + n.saturating_sub(i + 1)).min(5) as u32
}

/// One panel: caption, y-axis label and the quantity drawn.
struct PanelSpec {
    caption: &'static str,
    y_desc: &'static str,
    value: fn(&TrajectoryRow) -> f64,
}

/// The eight panels, in reading order (two rows of four).
const PANELS: [PanelSpec; 8] = [
    panel("Altitude", "altitude (km)", |r| r.h_m / 1000.0),
    panel("Latitude", "latitude (deg)", |r| r.lat_deg),
    panel("Speed", "speed (m/s)", |r| r.v_mps),
    panel("Flight-path angle", "flight-path angle (deg)", |r| {
        r.gamma_deg
    }),
    panel("Heading", "heading (deg)", |r| r.chi_deg),
    panel("Longitude", "longitude (deg)", |r| r.lon_deg),
    panel("Control angle alpha", "alpha (deg)", |r| r.alpha_deg),
    panel("Control angle beta", "beta (deg)", |r| r.beta_deg),
];

/// A panel of [`PANELS`].
const fn panel(
    caption: &'static str,
    y_desc: &'static str,
    value: fn(&TrajectoryRow) -> f64,
) -> PanelSpec {
    PanelSpec {
        caption,
        y_desc,
        value,
    }
}

/// Draws `series` (legend label, trajectory) into one SVG at `out`, ~1400x1000 px: eight
/// panels against time (s): altitude (km), latitude (deg), speed (m/s), flight-path angle
/// (deg), heading (deg), longitude (deg), and the control angles alpha and beta (deg); one
/// line per series in a shared legend under `title`. `reference_tf_s`, if given, is drawn as
/// a dashed vertical line ("reference cut-off") in every panel.
pub fn trajectory_svg(
    out: &Path,
    series: &[(&str, &Trajectory)],
    reference_tf_s: Option<f64>,
    title: &str,
) -> Result<()> {
    if series.iter().all(|(_, t)| t.is_empty()) {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "no trajectory has a row".to_string(),
        });
    }
    let err = draw_err(out);
    let t_max = finite_range(
        series
            .iter()
            .flat_map(|(_, t)| t.iter().map(|r| r.t_s))
            .chain(reference_tf_s),
    )
    .map_or(1.0, |(_, hi)| hi);
    let t_min = finite_range(series.iter().flat_map(|(_, t)| t.iter().map(|r| r.t_s)))
        .map_or(0.0, |(lo, _)| lo.min(0.0));
    let (x0, x1) = (t_min, if t_max > t_min { t_max } else { t_min + 1.0 });

    let (root, body) = titled_picture(out, SIZE, title, 30)?;
    let mut entries: Vec<(String, Swatch)> = series
        .iter()
        .enumerate()
        .map(|(i, (label, _))| {
            (
                label.to_string(),
                Swatch::Line(color(i).stroke_width(line_width(i, series.len()) + 1)),
            )
        })
        .collect();
    if let Some(tf) = reference_tf_s {
        entries.push((
            format!("reference cut-off ({tf:.2} s)"),
            Swatch::Dashed(BLACK.mix(0.6).stroke_width(2)),
        ));
    }
    let width = body.dim_in_pixel().0 as i32;
    let (legend, grid) = body.split_vertically(legend_height(&entries, width, 18, 28) + 6);
    draw_legend(&legend, &entries, 18, 28).map_err(&err)?;

    for (area, spec) in grid.split_evenly((2, 4)).iter().zip(&PANELS) {
        let lines: Vec<Vec<(f64, f64)>> = series
            .iter()
            .map(|(_, t)| {
                let pts: Vec<(f64, f64)> = t
                    .iter()
                    .map(|r| (r.t_s, (spec.value)(r)))
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .collect();
                pts
            })
            .collect();
        draw_panel(area, spec, &lines, (x0, x1), reference_tf_s, out)?;
    }
    presented(&root, out)
}

/// The panels' sizes.
const LAYOUT: PanelLayout = PanelLayout {
    margin: 10,
    margin_right: 18,
    caption_px: 20,
    x_area: 44,
    y_area: 72,
    font: 14,
    x_labels: 6,
    y_labels: 6,
};

/// One panel: a line per series (`lines`, time against the panel's value, simplified to the
/// pixel), and the reference cut-off dashed when known.
fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    spec: &PanelSpec,
    lines: &[Vec<(f64, f64)>],
    (x0, x1): (f64, f64),
    reference_tf_s: Option<f64>,
    out: &Path,
) -> Result<()> {
    let err = draw_err(out);
    let (lo, hi) = finite_range(lines.iter().flatten().map(|p| p.1)).unwrap_or((0.0, 1.0));
    let (y0, y1) = padded(lo, hi, 0.05);
    let mut chart = time_panel(
        area,
        &LAYOUT,
        (spec.caption, spec.y_desc),
        (x0, x1),
        (y0, y1),
        out,
    )?;
    if let Some(tf) = reference_tf_s.filter(|v| v.is_finite()) {
        chart
            .draw_series(DashedLineSeries::new(
                [(tf, y0), (tf, y1)],
                6,
                5,
                BLACK.mix(0.6).stroke_width(2),
            ))
            .map_err(&err)?;
    }
    let (w, h) = chart.plotting_area().dim_in_pixel();
    let (sx, sy) = (f64::from(w) / (x1 - x0), f64::from(h) / (y1 - y0));
    for (i, pts) in lines.iter().enumerate() {
        let pts = simplify(pts, sx, sy, TOL_PX);
        chart
            .draw_series(LineSeries::new(
                pts,
                color(i).stroke_width(line_width(i, lines.len())),
            ))
            .map_err(&err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{svg_with, temp_dir};

    fn synthetic(scale: f64, n: usize) -> Trajectory {
        (0..n)
            .map(|i| {
                let s = i as f64 * 0.01;
                TrajectoryRow {
                    tick: i as u64,
                    t_s: s,
                    h_m: 118_640.0 + scale * 500.0 * s,
                    lon_deg: 0.05 * s,
                    lat_deg: 2.044 - 1e-4 * s,
                    v_mps: 5418.0 + scale * 25.0 * s,
                    gamma_deg: 9.5 - 0.12 * s,
                    chi_deg: -0.036 - 0.001 * s,
                    m_kg: 17_428.0 - 130.0 * s,
                    alpha_deg: -40.0 + scale * s,
                    beta_deg: -1.4 + 0.05 * s,
                    cmd_seq: 0,
                    cmd_answers_tick: 0,
                    last: u8::from(i + 1 == n),
                }
            })
            .collect()
    }

    #[test]
    fn renders_panels_axes_and_legend() {
        let d = temp_dir("traj-svg");
        let out = d.join("trajectory.svg");
        let (a, b) = (synthetic(1.0, 4600), synthetic(0.9, 5300));
        let title = "Guided vs unguided trajectory, kT = 0.90";
        trajectory_svg(&out, &[("nominal", &a), ("guided", &b)], Some(46.0), title).unwrap();
        let svg = svg_with(
            &out,
            &[
                title,
                "time (s)",
                "altitude (km)",
                "latitude (deg)",
                "speed (m/s)",
                "flight-path angle (deg)",
                "heading (deg)",
                "longitude (deg)",
                "alpha (deg)",
                "beta (deg)",
                "nominal",
                "guided",
                "reference cut-off (46.00 s)",
            ],
        );
        assert!(svg.contains(r#"width="1400""#) && svg.contains(r#"height="1000""#));
    }

    #[test]
    fn empty_input_and_bad_output_are_typed_errors() {
        let d = temp_dir("traj-svg-err");
        let out = d.join("t.svg");
        let empty = Trajectory::default();
        let e = trajectory_svg(&out, &[("x", &empty)], None, "t").unwrap_err();
        assert!(matches!(&e, PlotError::NoData { path, .. } if path == &out));
        let bad = d.join("missing-folder").join("t.svg");
        let a = synthetic(1.0, 10);
        let e = trajectory_svg(&bad, &[("a", &a)], None, "t").unwrap_err();
        assert!(
            matches!(&e, PlotError::Draw { path, .. } if path == &bad),
            "{e:?}"
        );
    }
}
