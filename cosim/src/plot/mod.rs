//! SVG plots of a run's output files: the trajectory panels (paper Figs. 6-8), the
//! convergence of the reference generator (Figs. 9-10), HdrHistogram percentile curves of the
//! latencies and a histogram of the deadline slack.
//!
//! Everything here is a pure function of file contents: the readers ([`read_trajectory`],
//! [`read_reference`], [`read_hgrm`], [`read_slack`]) parse the files a run writes and reject
//! malformed ones with a [`PlotError`] naming the file; the `*_svg` functions draw one SVG
//! file each with `plotters`' SVG backend (text is written as `<text>` elements, no fonts are
//! needed).

mod convergence;
pub mod distribution;
mod latency;
pub mod outputs;
mod read;
mod trajectory;

use std::path::{Path, PathBuf};

use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

pub use convergence::convergence_svg;
pub use latency::{latency_svg, slack_histogram_svg};
pub use read::{
    ConvergenceRow, Iterate, ReferenceNode, ReferenceRecord, ReferenceSample, ReferenceTarget,
    Trajectory, read_hgrm, read_reference, read_slack, read_trajectory,
};
pub use trajectory::trajectory_svg;

/// What can go wrong reading a run's files or drawing a plot. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file cannot be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{}: empty file (no header line)", path.display())]
    NoHeader {
        /// The file.
        path: PathBuf,
    },
    /// A column the reader needs is not in the CSV header.
    #[error("{}: header has no column `{column}`", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column name.
        column: &'static str,
    },
    /// A line cannot be parsed.
    #[error("{}: line {line}: {what}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// `reference.json` cannot be read as its record (the error names the file and, for a
    /// bad record, the field).
    #[error(transparent)]
    Record(#[from] shared_types::records::RecordError),
    /// There is nothing to draw (no series, or no data in any of them).
    #[error("{}: nothing to plot: {what}", path.display())]
    NoData {
        /// The output file that was not drawn.
        path: PathBuf,
        /// What is missing.
        what: String,
    },
    /// The SVG backend failed (e.g. the output folder does not exist).
    #[error("{}: cannot draw: {what}", path.display())]
    Draw {
        /// The output file.
        path: PathBuf,
        /// The backend's error.
        what: String,
    },
}

/// Result of this module.
pub type Result<T> = std::result::Result<T, PlotError>;

/// A `map_err` adapter turning a plotters error into [`PlotError::Draw`] for `out`.
fn draw_err<E: std::fmt::Display>(out: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: out.to_path_buf(),
        what: e.to_string(),
    }
}

/// Line colours (colour-blind friendly, "tableau 10"), used in series order.
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of series `i`.
fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Font family of all text.
const FONT: &str = "sans-serif";

/// The labels and grid of every chart: tick labels at `font` px, the axis names 2 px larger,
/// the light grid lines `light` black and the bold ones `bold` (mostly three times `light`).
fn house_style<'m, 'a, 'b, X, Y, XT, YT, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    font: u32,
    light: f64,
    bold: f64,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged<ValueType = XT> + ValueFormatter<XT>,
    Y: Ranged<ValueType = YT> + ValueFormatter<YT>,
    DB: DrawingBackend,
{
    mesh.label_style((FONT, font))
        .axis_desc_style((FONT, font + 2))
        .light_line_style(BLACK.mix(light))
        .bold_line_style(BLACK.mix(bold))
}

/// Writes the picture of `root` to `out`.
fn presented(root: &DrawingArea<SVGBackend<'_>, Shift>, out: &Path) -> Result<()> {
    root.present().map_err(draw_err(out))
}

/// A white picture of `size` px at `out` and its area below `title` (bold, `title_px`).
fn titled_picture<'a>(
    out: &'a Path,
    size: (u32, u32),
    title: &str,
    title_px: u32,
) -> Result<(
    DrawingArea<SVGBackend<'a>, Shift>,
    DrawingArea<SVGBackend<'a>, Shift>,
)> {
    let err = draw_err(out);
    let root = SVGBackend::new(out, size).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let body = root
        .titled(title, (FONT, title_px).into_font().style(FontStyle::Bold))
        .map_err(&err)?;
    Ok((root, body))
}

/// The sizes of a time-series panel, px: outer and right margins, caption font, the x and y
/// label areas, tick-label font, and the tick counts of x and y.
struct PanelLayout {
    margin: u32,
    margin_right: u32,
    caption_px: u32,
    x_area: u32,
    y_area: u32,
    font: u32,
    x_labels: usize,
    y_labels: usize,
}

/// The chart of a panel of time (s) against `y_desc` over `x` by `y` on `area`, its house-style
/// mesh drawn, ticks labelled with the decimals of each span.
fn time_panel<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    layout: &PanelLayout,
    (caption, y_desc): (&str, &str),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    out: &Path,
) -> Result<ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>> {
    let err = draw_err(out);
    let dec = decimals_for(y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .margin(layout.margin)
        .margin_right(layout.margin_right)
        .caption(caption, (FONT, layout.caption_px))
        .x_label_area_size(layout.x_area)
        .y_label_area_size(layout.y_area)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&err)?;
    house_style(
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(y_desc)
            .x_labels(layout.x_labels)
            .y_labels(layout.y_labels)
            .x_label_formatter(&|v| tick_label(*v, decimals_for(x1 - x0)))
            .y_label_formatter(&|v| tick_label(*v, dec)),
        layout.font,
        0.04,
        0.04 * 3.0,
    )
    .draw()
    .map_err(&err)?;
    Ok(chart)
}

/// How a legend entry's sample is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    /// A solid line.
    Line(ShapeStyle),
    /// A dashed line.
    Dashed(ShapeStyle),
    /// A filled block (histogram bars).
    Block(ShapeStyle),
}

/// Legend geometry: sample width, gap between sample and label, gap between entries, left
/// start, px.
const LEGEND_SWATCH_W: i32 = 34;
const LEGEND_LABEL_GAP: i32 = 8;
const LEGEND_ENTRY_GAP: i32 = 36;
const LEGEND_X0: i32 = 60;

/// Where each legend entry starts (its sample's left end and vertical centre) when laid out
/// left to right in a strip `width` px wide, wrapping onto rows `row_h` px apart.
fn legend_layout(
    entries: &[(String, Swatch)],
    width: i32,
    font_size: u32,
    row_h: i32,
) -> Vec<(i32, i32)> {
    let (mut x, mut y) = (LEGEND_X0, row_h / 2);
    entries
        .iter()
        .map(|(label, _)| {
            let w = LEGEND_SWATCH_W
                + LEGEND_LABEL_GAP
                + label_width(label, font_size)
                + LEGEND_ENTRY_GAP;
            if x > LEGEND_X0 && x + w > width {
                x = LEGEND_X0;
                y += row_h;
            }
            let at = (x, y);
            x += w;
            at
        })
        .collect()
}

/// The height in px of the legend strip [`draw_legend`] draws.
fn legend_height(entries: &[(String, Swatch)], width: i32, font_size: u32, row_h: i32) -> i32 {
    legend_layout(entries, width, font_size, row_h)
        .last()
        .map_or(0, |(_, y)| y + row_h / 2 + 4)
}

/// Draws a legend strip into `area`: one sample and label per entry, left to right, wrapping
/// onto a new row when the strip's width is used up (rows `row_h` px apart).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Swatch)],
    font_size: u32,
    row_h: i32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let width = area.dim_in_pixel().0 as i32;
    let layout = legend_layout(entries, width, font_size, row_h);
    for ((label, swatch), &(x, y)) in entries.iter().zip(&layout) {
        match swatch {
            Swatch::Line(style) => {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + LEGEND_SWATCH_W, y)],
                    *style,
                ))?;
            }
            Swatch::Dashed(style) => {
                for k in 0..4 {
                    area.draw(&PathElement::new(
                        vec![(x + 9 * k, y), (x + 9 * k + 5, y)],
                        *style,
                    ))?;
                }
            }
            Swatch::Block(style) => {
                area.draw(&Rectangle::new(
                    [(x, y - 7), (x + LEGEND_SWATCH_W, y + 7)],
                    *style,
                ))?;
            }
        }
        area.draw(&Text::new(
            label.clone(),
            (x + LEGEND_SWATCH_W + LEGEND_LABEL_GAP, y),
            (FONT, font_size).into_font().color(&BLACK).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Left,
                    plotters::style::text_anchor::VPos::Center,
                ),
            ),
        ))?;
    }
    Ok(())
}

/// Estimated width of `label` in px at `font_size` (sans-serif, average glyph width).
fn label_width(label: &str, font_size: u32) -> i32 {
    (label.chars().count() as f64 * font_size as f64 * 0.5).ceil() as i32
}

/// The finite range of `values`, `None` if none is finite.
fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `(lo, hi)` widened by `frac` of its span on both sides; a flat range gets a small span
/// around its value so that the axis still has ticks.
fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 && span > 1e-9 * lo.abs().max(hi.abs()) {
        (lo - frac * span, hi + frac * span)
    } else {
        let d = (0.05 * lo.abs()).max(1e-3);
        (lo - d, hi + d)
    }
}

/// Number of decimals for tick labels of an axis spanning `span` with about 5 ticks.
fn decimals_for(span: f64) -> usize {
    if !(span.is_finite() && span > 0.0) {
        return 2;
    }
    let step = span / 5.0;
    (-step.log10().floor()).clamp(0.0, 8.0) as usize
}

/// A tick label with `decimals` decimals, without a "-0".
fn tick_label(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Simplifies a line for drawing (Ramer-Douglas-Peucker): keeps the fewest points whose
/// polyline stays within `tol_px` pixels of every dropped point, with `sx`, `sy` the pixels
/// per data unit of the axes. Long smooth stretches become long segments (plotters draws on
/// whole pixels, so dense points would show as a staircase), and spikes survive.
fn simplify(points: &[(f64, f64)], sx: f64, sy: f64, tol_px: f64) -> Vec<(f64, f64)> {
    let n = points.len();
    if n <= 2 {
        return points.to_vec();
    }
    let px: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x * sx, y * sy)).collect();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0usize, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px[a], px[b]);
        let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
        let len = dx.hypot(dy);
        let (mut worst, mut at) = (0.0, a);
        for (i, p) in px.iter().enumerate().take(b).skip(a + 1) {
            let d = if len > 0.0 {
                ((p.0 - pa.0) * dy - (p.1 - pa.1) * dx).abs() / len
            } else {
                (p.0 - pa.0).hypot(p.1 - pa.1)
            };
            if d > worst {
                worst = d;
                at = i;
            }
        }
        if worst > tol_px {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

#[cfg(test)]
mod test_util {
    use std::path::PathBuf;

    /// A fresh temp folder for one test.
    pub fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("monitor-plot-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// `name` in a fresh temp folder for one test ([`temp_dir`]).
    pub fn temp_file(tag: &str, name: &str) -> PathBuf {
        temp_dir(tag).join(name)
    }

    /// The SVG's text ([`svg_text`]), after checking that it holds each of `texts`.
    pub fn svg_with(path: &std::path::Path, texts: &[&str]) -> String {
        let svg = svg_text(path);
        for text in texts {
            assert_text(&svg, text);
        }
        svg
    }

    /// The SVG's text, after checking it exists and is non-empty.
    pub fn svg_text(path: &std::path::Path) -> String {
        let s = std::fs::read_to_string(path).unwrap();
        assert!(s.len() > 500, "{} is nearly empty", path.display());
        assert!(s.contains("<svg"), "{} is not an SVG", path.display());
        s
    }

    /// Asserts that `svg` has a `<text>` element holding `needle`.
    pub fn assert_text(svg: &str, needle: &str) {
        let found = svg.split("<text").skip(1).any(|t| {
            t.split_once('>')
                .and_then(|(_, rest)| rest.split_once("</text>"))
                .is_some_and(|(inner, _)| inner.contains(needle))
        });
        assert!(found, "no <text> element contains {needle:?}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_follow_the_span() {
        assert_eq!(decimals_for(25_000.0), 0);
        assert_eq!(decimals_for(10.0), 0);
        assert_eq!(decimals_for(0.1), 2);
        assert_eq!(tick_label(-0.0001, 2), "0.00");
        assert_eq!(tick_label(-1.5, 1), "-1.5");
    }

    #[test]
    fn simplify_keeps_spikes_and_ends() {
        let mut p: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.0)).collect();
        p[5_001].1 = 7.0;
        p[7_003].1 = -3.0;
        // 0.1 px per unit: the spikes are 0.7 and 0.3 px high.
        let d = simplify(&p, 0.1, 0.1, 0.2);
        assert_eq!(d.first(), p.first());
        assert_eq!(d.last(), p.last());
        assert!(d.contains(&(5_001.0, 7.0)));
        assert!(d.contains(&(7_003.0, -3.0)));
        assert!(d.len() <= 9, "{}", d.len());
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        // A parabola keeps enough points to stay within tolerance.
        let q: Vec<(f64, f64)> = (0..=1000)
            .map(|i| (i as f64, (i * i) as f64 / 1000.0))
            .collect();
        let d = simplify(&q, 1.0, 1.0, 0.5);
        assert!(d.len() > 10 && d.len() < 100, "{}", d.len());
    }

    #[test]
    fn padded_range_is_never_flat() {
        let (lo, hi) = padded(3.0, 3.0, 0.05);
        assert!(lo < 3.0 && hi > 3.0);
        let (lo, hi) = padded(0.0, 0.0, 0.05);
        assert!(lo < 0.0 && hi > 0.0);
        assert_eq!(finite_range([f64::NAN, 2.0, -1.0]), Some((-1.0, 2.0)));
        assert_eq!(finite_range([f64::NAN]), None);
    }
}
