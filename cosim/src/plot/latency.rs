//! Timing plots: HdrHistogram percentile curves of latencies and a histogram of the deadline
//! slack.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::{
    FONT, PlotError, Result, Swatch, color, decimals_for, draw_err, draw_legend, finite_range,
    house_style, legend_height, padded, presented, read_hgrm, tick_label, titled_picture,
};

/// Picture size of both plots, px.
const SIZE: (u32, u32) = (1200, 760);

/// The x position of percentile `p` (a fraction below 1): `log10(1 / (1 - p))`, so that 0,
/// 90%, 99%, 99.9%, ... are 0, 1, 2, 3, ...
fn percentile_x(p: f64) -> f64 {
    (1.0 / (1.0 - p)).log10()
}

/// The tick label at x = `k` nines: "0%", "90%", "99%", "99.9%", ...; empty between them.
fn percentile_tick(x: f64) -> String {
    let k = x.round();
    if (x - k).abs() > 1e-6 || k < 0.0 {
        return String::new();
    }
    match k as u32 {
        0 => "0%".to_string(),
        1 => "90%".to_string(),
        2 => "99%".to_string(),
        k => format!("99.{}%", "9".repeat(k as usize - 2)),
    }
}

/// The largest 1, 2 or 5 times a power of ten at or below `v` (> 0).
fn nice_floor(v: f64) -> f64 {
    let e = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * e)
        .find(|c| *c <= v)
        .unwrap_or(e)
}

/// A latency in us with sensible precision.
fn us_text(v: f64) -> String {
    let decimals = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.decimals$}")
}

/// A log-axis tick label in us.
fn log_tick(v: f64) -> String {
    if v >= 1.0 {
        let r = v.round();
        if (v - r).abs() < 1e-6 * v.max(1.0) {
            format!("{r:.0}")
        } else {
            format!("{v:.1}")
        }
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The value at the first row with percentile >= `p`.
fn value_at(rows: &[(f64, f64)], p: f64) -> Option<f64> {
    rows.iter().find(|r| r.1 >= p).map(|r| r.0)
}

/// Draws HdrHistogram-style percentile curves into one SVG at `out` (~1200x760 px): one line
/// per `(legend label, .hgrm file)`; x is the percentile on the usual log scale of
/// `1/(1-p)` (ticks 0%, 90%, 99%, 99.9%, ...), y the latency in microseconds on a log scale
/// (latencies of different modes differ by decades). The maximum (percentile 1, which has no
/// finite x) and the median and 99th percentile are given in each legend label. A file with
/// an empty histogram gives a legend entry "(no samples)" and no line.
pub fn latency_svg(out: &Path, series: &[(&str, &Path)], title: &str) -> Result<()> {
    let data: Vec<(&str, Vec<(f64, f64)>)> = series
        .iter()
        .map(|(label, path)| Ok((*label, read_hgrm(path)?)))
        .collect::<Result<_>>()?;
    let all = || data.iter().flat_map(|(_, rows)| rows.iter());
    if all().next().is_none() {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "every histogram is empty".to_string(),
        });
    }
    let err = draw_err(out);
    let x_max = all()
        .filter(|r| r.1 < 1.0)
        .map(|r| percentile_x(r.1))
        .fold(0.0f64, f64::max)
        .ceil()
        .max(2.0);
    let positive = finite_range(all().map(|r| r.0).filter(|v| *v > 0.0));
    let (v_lo, v_hi) = positive.unwrap_or((1.0, 10.0));
    // Zero values (e.g. a step that never ran) are drawn on the floor of the axis.
    let floor = nice_floor(v_lo / 1.3);
    let top = 10f64.powf((v_hi * 1.5).log10().ceil()).max(floor * 10.0);

    let entries: Vec<(String, Swatch)> = data
        .iter()
        .enumerate()
        .map(|(i, (label, rows))| {
            let text = match (value_at(rows, 0.5), rows.last()) {
                (Some(p50), Some(max)) => format!(
                    "{label} (median {}, max {} us)",
                    us_text(p50),
                    us_text(max.0)
                ),
                _ => format!("{label} (no samples)"),
            };
            (text, Swatch::Line(color(i).stroke_width(3)))
        })
        .collect();
    let (root, plot) = titled_with_legend(out, title, &entries)?;
    let mut chart = chart_builder(&plot, 86)
        .build_cartesian_2d(0.0..x_max, (floor..top).log_scale())
        .map_err(&err)?;
    house_style(
        chart
            .configure_mesh()
            .x_desc("percentile (log scale of 1/(1-p))")
            .y_desc("latency (us, log scale)")
            .x_labels(x_max as usize + 1)
            .x_label_formatter(&|v| percentile_tick(*v))
            .y_label_formatter(&|v| log_tick(*v)),
        17,
        0.05,
        0.05 * 3.0,
    )
    .draw()
    .map_err(&err)?;
    for (i, (_, rows)) in data.iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.1 < 1.0)
            .map(|r| (percentile_x(r.1), r.0.max(floor)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color(i).stroke_width(3)))
            .map_err(&err)?;
    }
    presented(&root, out)
}

/// Number of histogram bins.
const BINS: usize = 60;

/// Draws a histogram of deadline slack (us) per `(legend label, values)` into one SVG at `out`
/// (~1200x760 px), one translucent bar set per series, with a red vertical line at 0 labelled
/// "deadline" (left of it the command was late; each late tick is also marked by a red
/// triangle on the axis). The x axis spans the 0.1%..99.9% quantiles of
/// all values (and 0); the few values beyond are counted in the edge bins and reported as
/// "off-scale" in the legend, which also gives each series' count, misses and median.
pub fn slack_histogram_svg(out: &Path, series: &[(&str, &[f64])], title: &str) -> Result<()> {
    let mut all: Vec<f64> = series
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    if all.is_empty() {
        return Err(PlotError::NoData {
            path: out.to_path_buf(),
            what: "no slack value in any series".to_string(),
        });
    }
    all.sort_by(f64::total_cmp);
    let (lo, hi) = slack_axis(&all);
    let w = (hi - lo) / BINS as f64;
    let counts = bin_counts(series, lo, hi);
    let c_max = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let err = draw_err(out);
    let (x0, x1) = padded(lo, hi, 0.03);
    let (y0, y1) = (0.0, c_max * 1.12);

    let entries = slack_legend(series, lo, hi);
    let (root, plot) = titled_with_legend(out, title, &entries)?;
    let mut chart = chart_builder(&plot, 80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&err)?;
    let xdec = decimals_for(x1 - x0);
    house_style(
        chart
            .configure_mesh()
            .x_desc("deadline slack (us): command in the plant's hands before its tick; < 0 = late")
            .y_desc("due ticks")
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&|v| tick_label(*v, xdec))
            .y_label_formatter(&|v| tick_label(*v, 0)),
        17,
        0.05,
        0.05 * 3.0,
    )
    .draw()
    .map_err(&err)?;
    for (i, c) in counts.iter().enumerate() {
        let col = color(i);
        chart
            .draw_series(c.iter().enumerate().filter(|(_, n)| **n > 0).map(|(b, n)| {
                let xa = lo + b as f64 * w;
                Rectangle::new([(xa, 0.0), (xa + w, *n as f64)], col.mix(0.35).filled())
            }))
            .map_err(&err)?;
        // Outline as a step line so overlapping series stay distinguishable.
        let mut step = vec![(lo, 0.0)];
        for (b, n) in c.iter().enumerate() {
            let xa = lo + b as f64 * w;
            step.push((xa, *n as f64));
            step.push((xa + w, *n as f64));
        }
        step.push((hi, 0.0));
        chart
            .draw_series(LineSeries::new(step, col.stroke_width(2)))
            .map_err(&err)?;
    }
    draw_deadline(&mut chart, &all, lo, (y0, y1)).map_err(&err)?;
    presented(&root, out)
}

/// The x axis of the slack histogram over the sorted finite values `all`: all values and
/// 0, unless a few outliers (e.g. a stalled tick) would squeeze the rest into a few bins: then
/// the 0.1%..99.9% quantiles (and 0), the values beyond counted as off-scale in the legend.
fn slack_axis(all: &[f64]) -> (f64, f64) {
    let q = |f: f64| all[((all.len() - 1) as f64 * f).round() as usize];
    // The axis spans all values and 0, unless a few outliers (e.g. a stalled tick) would
    // squeeze the rest into a few bins: then the 0.1%..99.9% quantiles (and 0), and the
    // values beyond are not binned but counted as off-scale in the legend.
    let (full_lo, full_hi) = (all[0].min(0.0), all[all.len() - 1].max(0.0));
    let (rob_lo, rob_hi) = (q(0.001).min(0.0), q(0.999).max(0.0));
    if full_hi - full_lo <= 4.0 * (rob_hi - rob_lo) {
        (full_lo, full_hi)
    } else {
        (rob_lo, rob_hi)
    }
}

/// Each series' values binned into [`BINS`] bins over `lo..=hi` (values beyond not binned).
fn bin_counts(series: &[(&str, &[f64])], lo: f64, hi: f64) -> Vec<Vec<u64>> {
    let w = (hi - lo) / BINS as f64;
    let bin = |v: f64| (((v - lo) / w).floor().max(0.0) as usize).min(BINS - 1);
    series
        .iter()
        .map(|(_, v)| {
            let mut c = vec![0u64; BINS];
            for &x in v.iter().filter(|x| x.is_finite() && (lo..=hi).contains(*x)) {
                c[bin(x)] += 1;
            }
            c
        })
        .collect()
}

/// The legend of the slack histogram: each series' count, late ticks, median and off-scale
/// values, then the deadline line.
fn slack_legend(series: &[(&str, &[f64])], lo: f64, hi: f64) -> Vec<(String, Swatch)> {
    series
        .iter()
        .enumerate()
        .map(|(i, (label, values))| {
            let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
            let off = finite.iter().filter(|&&v| v < lo || v > hi).count();
            let late = finite.iter().filter(|&&v| v < 0.0).count();
            let mut sorted = finite.clone();
            sorted.sort_by(f64::total_cmp);
            let mut text = format!("{label} (n = {}, {late} late", finite.len());
            if let Some(m) = sorted.get(sorted.len() / 2) {
                text.push_str(&format!(", median {} us", us_text_signed(*m)));
            }
            if off > 0 {
                text.push_str(&format!(", {off} off-scale"));
            }
            text.push(')');
            (text, Swatch::Block(color(i).mix(0.6).filled()))
        })
        .chain(std::iter::once((
            "deadline (slack 0)".to_string(),
            Swatch::Line(RED.stroke_width(3)),
        )))
        .collect()
}

/// The deadline on the slack histogram: a red line at 0 labelled "deadline", and a red
/// triangle on the axis for each late tick (they are few: a single one stays visible).
fn draw_deadline(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    all: &[f64],
    lo: f64,
    y: (f64, f64),
) -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>> {
    // Late ticks are few: mark each one on the axis so that a single one is visible.
    let late: Vec<f64> = all
        .iter()
        .copied()
        .filter(|v| *v < 0.0 && *v >= lo)
        .collect();
    chart.draw_series(
        late.iter()
            .map(|&v| TriangleMarker::new((v, y.1 * 0.015), 7, RED.filled())),
    )?;
    chart.draw_series(LineSeries::new(
        [(0.0, y.0), (0.0, y.1)],
        RED.stroke_width(3),
    ))?;
    chart.draw_series(std::iter::once(Text::new(
        "deadline",
        (0.0, y.1 * 0.97),
        (FONT, 18)
            .into_font()
            .color(&RED)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Top,
            )),
    )))?;
    Ok(())
}

/// The chart area of both plots in `plot`, with `y_area` px for the y labels.
fn chart_builder<'a, 'b>(
    plot: &'a DrawingArea<SVGBackend<'b>, Shift>,
    y_area: u32,
) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut b = ChartBuilder::on(plot);
    b.margin(16)
        .margin_right(30)
        .x_label_area_size(56)
        .y_label_area_size(y_area);
    b
}

/// A white picture at `out` with `title` and the legend `entries` drawn: the root (to
/// present) and the area under the legend.
fn titled_with_legend<'a>(
    out: &'a Path,
    title: &str,
    entries: &[(String, Swatch)],
) -> Result<(
    DrawingArea<SVGBackend<'a>, Shift>,
    DrawingArea<SVGBackend<'a>, Shift>,
)> {
    let err = draw_err(out);
    let (root, body) = titled_picture(out, SIZE, title, 28)?;
    let width = body.dim_in_pixel().0 as i32;
    let (legend, plot) = body.split_vertically(legend_height(entries, width, 17, 26) + 6);
    draw_legend(&legend, entries, 17, 26).map_err(&err)?;
    Ok((root, plot))
}

/// A signed value in us with sensible precision.
fn us_text_signed(v: f64) -> String {
    if v < 0.0 {
        format!("-{}", us_text(-v))
    } else {
        us_text(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_text, svg_text, svg_with, temp_dir};

    /// A small `.hgrm` file in the monitor's format.
    fn hgrm(path: &Path, scale: f64) {
        let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
        let ps = [0.0, 0.5, 0.75, 0.9, 0.99, 0.999, 0.9995];
        for (i, p) in ps.iter().enumerate() {
            s.push_str(&format!(
                "{:12.3} {:.12} {:10} {:14.2}\n",
                scale * (1.0 + i as f64),
                p,
                i + 1,
                1.0 / (1.0 - p)
            ));
        }
        s.push_str(&format!("{:12.3} {:.12} {:10}\n", scale * 20.0, 1.0, 2000));
        s.push_str("#[Mean    =       20.113, StdDeviation   =        9.840]\n");
        std::fs::write(path, s).unwrap();
    }

    #[test]
    fn percentile_ticks() {
        assert_eq!(percentile_tick(0.0), "0%");
        assert_eq!(percentile_tick(1.0), "90%");
        assert_eq!(percentile_tick(2.0), "99%");
        assert_eq!(percentile_tick(3.0), "99.9%");
        assert_eq!(percentile_tick(4.0), "99.99%");
        assert_eq!(percentile_tick(2.5), "");
        assert!((percentile_x(0.999) - 3.0).abs() < 1e-9);
        assert_eq!(log_tick(100.0), "100");
        assert_eq!(log_tick(0.5), "0.5");
        assert_eq!(nice_floor(7.3), 5.0);
        assert_eq!(nice_floor(1.0), 1.0);
        assert_eq!(nice_floor(399.0), 200.0);
        assert!((nice_floor(0.03) - 0.02).abs() < 1e-12);
    }

    #[test]
    fn latency_renders_curves_ticks_and_legend() {
        let d = temp_dir("lat-svg");
        let (a, b, empty) = (d.join("a.hgrm"), d.join("b.hgrm"), d.join("e.hgrm"));
        hgrm(&a, 30.0);
        hgrm(&b, 700.0);
        std::fs::write(&empty, "Value Percentile TotalCount 1/(1-Percentile)\n\n").unwrap();
        let out = d.join("latency.svg");
        let title = "Guidance latency, linear vs QP";
        latency_svg(
            &out,
            &[
                ("compute linear", &a),
                ("compute qp", &b),
                ("unused", &empty),
            ],
            title,
        )
        .unwrap();
        svg_with(
            &out,
            &[
                title,
                "percentile (log scale of 1/(1-p))",
                "latency (us, log scale)",
                "compute linear (median 60.0, max 600 us)",
                "compute qp",
                "unused (no samples)",
                "0%",
                "90%",
                "99%",
                "99.9%",
                "99.99%",
            ],
        );
    }

    #[test]
    fn latency_errors_name_the_file() {
        let d = temp_dir("lat-svg-err");
        let bad = d.join("bad.hgrm");
        std::fs::write(&bad, "Value Percentile TotalCount\n12 abc 1\n").unwrap();
        let out = d.join("l.svg");
        let e = latency_svg(&out, &[("x", &bad)], "t").unwrap_err();
        assert!(
            matches!(&e, PlotError::Parse { path, .. } if path == &bad),
            "{e:?}"
        );
        assert!(e.to_string().contains("bad.hgrm"));
        let empty = d.join("e.hgrm");
        std::fs::write(&empty, "Value Percentile TotalCount\n").unwrap();
        let e = latency_svg(&out, &[("x", &empty)], "t").unwrap_err();
        assert!(matches!(&e, PlotError::NoData { path, .. } if path == &out));
    }

    #[test]
    fn slack_histogram_renders_bars_deadline_and_legend() {
        let d = temp_dir("slack-svg");
        let out = d.join("slack.svg");
        let a: Vec<f64> = (0..500).map(|i| 9_000.0 + (i % 37) as f64 * 20.0).collect();
        let mut b: Vec<f64> = (0..500).map(|i| 8_000.0 + (i % 53) as f64 * 30.0).collect();
        b.push(-250.0);
        b.push(-9_000_000.0);
        let title = "Deadline slack, real time";
        slack_histogram_svg(&out, &[("linear", &a), ("qp", &b)], title).unwrap();
        svg_with(
            &out,
            &[
                title,
                "deadline slack (us)",
                "due ticks",
                "deadline",
                "linear (n = 500, 0 late",
                "qp (n = 502, 2 late",
                "1 off-scale",
            ],
        );
        let e = slack_histogram_svg(&out, &[("x", &[])], "t").unwrap_err();
        assert!(matches!(&e, PlotError::NoData { path, .. } if path == &out));
        // All-zero slack (a lockstep run) still draws.
        slack_histogram_svg(&out, &[("lockstep", &[0.0; 10])], "zeros").unwrap();
        assert_text(&svg_text(&out), "lockstep (n = 10, 0 late");
    }
}
