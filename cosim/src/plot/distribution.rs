//! The plots of a Monte Carlo campaign (`cosim campaign`): scatter panels of two terminal
//! errors side by side per mode, empirical CDFs, and proportions with their intervals.
//! Pure functions of the values given: the same values give the same bytes.

use std::path::Path;

use plotters::prelude::*;

use super::{
    FONT, PlotError, Result, Swatch, color, decimals_for, draw_err, draw_legend, finite_range,
    house_style, legend_height, padded, presented, tick_label, titled_picture,
};

/// Picture height, px; width grows with the number of panels.
const HEIGHT: u32 = 640;
/// Width of one scatter panel, px.
const PANEL_W: u32 = 620;

/// One scatter panel: its title, the points and the tolerance box (half-widths) drawn
/// around the origin.
pub struct ScatterPanel<'a> {
    /// Panel title (the mode).
    pub title: &'a str,
    /// (x, y) points.
    pub points: &'a [(f64, f64)],
    /// Tolerances of x and y: a box around (0, 0).
    pub tolerance: Option<(f64, f64)>,
}

/// Scatter panels side by side with the same axes, into one SVG at `out`.
pub fn scatter_svg(
    out: &Path,
    title: &str,
    labels: (&str, &str),
    panels: &[ScatterPanel],
) -> Result<()> {
    // The axes span the points and the tolerance boxes.
    let boxes = || panels.iter().filter_map(|p| p.tolerance);
    let xs = finite_range(
        panels
            .iter()
            .flat_map(|p| p.points.iter().map(|q| q.0))
            .chain(boxes().flat_map(|(t, _)| [-t, t])),
    );
    let ys = finite_range(
        panels
            .iter()
            .flat_map(|p| p.points.iter().map(|q| q.1))
            .chain(boxes().flat_map(|(_, t)| [-t, t])),
    );
    let (Some((x0, x1)), Some((y0, y1))) = (xs, ys) else {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "no finite point in any panel".to_string(),
        });
    };
    let ((x0, x1), (y0, y1)) = (padded(x0, x1, 0.05), padded(y0, y1, 0.05));
    let err = draw_err(out);
    let width = PANEL_W * panels.len().max(1) as u32;
    let (root, body) = titled_picture(out, (width, HEIGHT), title, 26)?;
    let areas = body.split_evenly((1, panels.len().max(1)));
    let (xd, yd) = (decimals_for(x1 - x0), decimals_for(y1 - y0));
    for (i, (panel, area)) in panels.iter().zip(&areas).enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, (FONT, 20))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(&err)?;
        house_style(
            chart
                .configure_mesh()
                .x_desc(labels.0)
                .y_desc(labels.1)
                .x_labels(6)
                .y_labels(6)
                .x_label_formatter(&|v| tick_label(*v, xd))
                .y_label_formatter(&|v| tick_label(*v, yd)),
            14,
            0.05,
            0.15,
        )
        .draw()
        .map_err(&err)?;
        if let Some((tx, ty)) = panel.tolerance {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(-tx, -ty), (tx, ty)],
                    RED.mix(0.6).stroke_width(1),
                )))
                .map_err(&err)?;
        }
        let col = color(i);
        chart
            .draw_series(
                panel
                    .points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|&p| Circle::new(p, 2, col.mix(0.7).filled())),
            )
            .map_err(&err)?;
    }
    presented(&root, out)
}

/// Empirical CDFs of `series` (label, values) into one SVG at `out`; with `log_x`, x is
/// log10 of the values (the non-positive ones left out). `marker` (a tolerance) is drawn as
/// a red vertical line.
pub fn cdf_svg(
    out: &Path,
    title: &str,
    x_label: &str,
    series: &[(&str, &[f64])],
    log_x: bool,
    marker: Option<f64>,
) -> Result<()> {
    let tx = |v: f64| if log_x { v.log10() } else { v };
    let sorted: Vec<Vec<f64>> = series
        .iter()
        .map(|(_, v)| {
            let mut s: Vec<f64> = v
                .iter()
                .copied()
                .filter(|x| x.is_finite() && (!log_x || *x > 0.0))
                .map(tx)
                .collect();
            s.sort_by(f64::total_cmp);
            s
        })
        .collect();
    let mark = marker.filter(|m| !log_x || *m > 0.0).map(tx);
    let Some((x0, x1)) = finite_range(sorted.iter().flatten().copied().chain(mark)) else {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "no value in any series".to_string(),
        });
    };
    let (x0, x1) = padded(x0, x1, 0.03);
    let err = draw_err(out);
    let (root, body) = titled_picture(out, (1000, HEIGHT), title, 26)?;
    let entries: Vec<(String, Swatch)> = series
        .iter()
        .enumerate()
        .map(|(i, (l, v))| {
            (
                format!("{l} ({} values)", v.len()),
                Swatch::Line(color(i).stroke_width(3)),
            )
        })
        .collect();
    let w = body.dim_in_pixel().0 as i32;
    let (legend, plot) = body.split_vertically(legend_height(&entries, w, 16, 24) + 6);
    draw_legend(&legend, &entries, 16, 24).map_err(&err)?;
    let mut chart = ChartBuilder::on(&plot)
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..1.0)
        .map_err(&err)?;
    let xd = decimals_for(x1 - x0);
    let xfmt = |v: &f64| {
        if log_x {
            format!("1e{}", tick_label(*v, xd.min(1)))
        } else {
            tick_label(*v, xd)
        }
    };
    house_style(
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("fraction of flights")
            .x_labels(8)
            .y_labels(6)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&|v| tick_label(*v, 1)),
        14,
        0.05,
        0.15,
    )
    .draw()
    .map_err(&err)?;
    if let Some(m) = mark {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(m, 0.0), (m, 1.0)],
                RED.stroke_width(2),
            )))
            .map_err(&err)?;
    }
    for (i, s) in sorted.iter().enumerate() {
        let n = s.len() as f64;
        let mut step = Vec::with_capacity(2 * s.len());
        for (k, &x) in s.iter().enumerate() {
            step.push((x, k as f64 / n));
            step.push((x, (k + 1) as f64 / n));
        }
        chart
            .draw_series(LineSeries::new(step, color(i).stroke_width(2)))
            .map_err(&err)?;
    }
    presented(&root, out)
}

/// Proportions `(label, p, lo, hi)` as points with their interval bars, into one SVG.
pub fn proportion_svg(
    out: &Path,
    title: &str,
    y_label: &str,
    items: &[(&str, f64, f64, f64)],
) -> Result<()> {
    if items.is_empty() {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "no proportion".to_string(),
        });
    }
    let top = items.iter().map(|i| i.3).fold(0.0, f64::max);
    let y1 = if top > 0.0 { top * 1.15 } else { 1e-3 };
    let err = draw_err(out);
    let root = SVGBackend::new(out, (900, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let n = items.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24).into_font().style(FontStyle::Bold))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(-0.5..n - 0.5, 0.0..y1)
        .map_err(&err)?;
    let labels: Vec<String> = items.iter().map(|i| i.0.to_string()).collect();
    let yd = decimals_for(y1);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .y_desc(y_label)
        .x_labels(items.len())
        .x_label_formatter(&|v| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| tick_label(*v, yd + 1))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(&err)?;
    for (i, &(_, p, lo, hi)) in items.iter().enumerate() {
        let x = i as f64;
        let col = color(i);
        chart
            .draw_series([
                PathElement::new(vec![(x, lo), (x, hi)], col.stroke_width(3)),
                PathElement::new(vec![(x - 0.1, lo), (x + 0.1, lo)], col.stroke_width(2)),
                PathElement::new(vec![(x - 0.1, hi), (x + 0.1, hi)], col.stroke_width(2)),
            ])
            .map_err(&err)?;
        chart
            .draw_series(std::iter::once(Circle::new((x, p), 6, col.filled())))
            .map_err(&err)?;
    }
    presented(&root, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_text, svg_text, temp_dir};

    #[test]
    fn campaign_plots_draw_and_refuse_empty_data() {
        let d = temp_dir("campaign");
        let pts = [(0.1, -0.2), (0.3, 0.05)];
        let out = d.join("s.svg");
        let panels = [
            ScatterPanel {
                title: "linear",
                points: &pts,
                tolerance: Some((0.2, 0.1)),
            },
            ScatterPanel {
                title: "qp",
                points: &pts[..1],
                tolerance: None,
            },
        ];
        scatter_svg(&out, "h vs V", ("dh (m)", "dV (m/s)"), &panels).unwrap();
        assert_text(&svg_text(&out), "qp");
        let c = d.join("c.svg");
        cdf_svg(
            &c,
            "cdf",
            "|dh| (m)",
            &[("linear", &[1e-3, 1e-1, 2.0])],
            true,
            Some(1.0),
        )
        .unwrap();
        assert_text(&svg_text(&c), "linear (3 values)");
        assert!(cdf_svg(&c, "cdf", "x", &[("linear", &[0.0])], true, None).is_err());
        let p = d.join("p.svg");
        proportion_svg(&p, "miss", "p", &[("linear", 0.01, 0.0, 0.02)]).unwrap();
        assert_text(&svg_text(&p), "linear");
        let _ = std::fs::remove_dir_all(&d);
    }
}
