//! PNG line charts and histograms for the figures and reports (plotters' bitmap backend).
//!
//! Text is drawn with DejaVu Sans, embedded in the binary (`assets/fonts/`, Bitstream Vera
//! licence) and registered with plotters' `ab_glyph` font backend, so no fontconfig, freetype or
//! system font is needed.

use crate::{OfflineError, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// The embedded font (DejaVu Sans 2.37).
static FONT_TTF: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Font family name the charts ask for.
const FAMILY: &str = "sans-serif";

/// Registers the embedded font once per process.
fn ensure_font(path: &Path) -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_TTF).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(OfflineError::Plot {
            path: path.to_owned(),
            message: "the embedded font DejaVuSans.ttf could not be loaded".into(),
        })
    }
}

/// Line colours, in order (Tableau 10).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// One curve of a chart.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// (x, y) points in chart units; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Draw a marker at each point.
    pub markers: bool,
}

impl Line {
    /// A solid line in palette colour `i`.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, i: usize) -> Line {
        Line {
            label: label.into(),
            points,
            color: PALETTE[i % PALETTE.len()],
            dashed: false,
            markers: false,
        }
    }

    /// The same line, dashed.
    pub fn dashed(mut self) -> Line {
        self.dashed = true;
        self
    }

    /// The same line, with markers.
    pub fn with_markers(mut self) -> Line {
        self.markers = true;
        self
    }
}

/// Histogram bars: bin `i` covers `[edges[i], edges[i + 1])` with height `counts[i]`.
#[derive(Debug, Clone)]
pub struct Bars {
    /// Legend text.
    pub label: String,
    /// Bin edges, ascending, one more than `counts`.
    pub edges: Vec<f64>,
    /// Bar heights.
    pub counts: Vec<f64>,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendAt {
    /// The first corner (upper right, upper left, lower right, lower left) where the legend
    /// covers no curve; when every corner does, the y axis gets headroom above the data and
    /// the legend goes there (upper right).
    #[default]
    Auto,
    /// Upper right corner.
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
}

/// Pixels around the plot area that the caption, labels and margins take (approximately: the
/// legend placement needs the plot area's size, which plotters computes only while drawing).
const CAPTION_PX: f64 = 40.0;
const MARGIN_PX: f64 = 16.0;
const X_LABEL_AREA_PX: f64 = 52.0;
const Y_LABEL_AREA_PX: f64 = 96.0;
/// Legend geometry at the 16 px label font: row height, width per character, padding.
const LEGEND_ROW_PX: f64 = 22.0;
const LEGEND_CHAR_PX: f64 = 9.0;
const LEGEND_PAD_PX: f64 = 44.0;

/// A legend box in the plot area, as fractions of its width and height from a corner.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LegendBox {
    w: f64,
    h: f64,
}

impl LegendBox {
    /// The normalised rectangle (x0, x1, y0, y1; y up) of the box in `corner`.
    fn rect(self, corner: LegendAt) -> (f64, f64, f64, f64) {
        let (left, top) = match corner {
            LegendAt::UpperLeft => (true, true),
            LegendAt::LowerRight => (false, false),
            LegendAt::LowerLeft => (true, false),
            LegendAt::UpperRight | LegendAt::Auto => (false, true),
        };
        let (x0, x1) = if left {
            (0.0, self.w)
        } else {
            (1.0 - self.w, 1.0)
        };
        let (y0, y1) = if top {
            (1.0 - self.h, 1.0)
        } else {
            (0.0, self.h)
        };
        (x0, x1, y0, y1)
    }
}

/// One chart panel.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Caption.
    pub title: String,
    /// x-axis description, with its unit.
    pub x_label: String,
    /// y-axis description, with its unit.
    pub y_label: String,
    /// Curves.
    pub lines: Vec<Line>,
    /// Histogram bars, drawn under the curves.
    pub bars: Option<Bars>,
    /// Plot log10(y) with labels as powers of ten (non-positive y are skipped).
    pub y_log: bool,
    /// Fixed x range; default: the data's.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (in y units, not log10); default: the data's, padded.
    pub y_range: Option<(f64, f64)>,
    /// Legend corner.
    pub legend: LegendAt,
    /// On a log axis without a fixed range: decades shown below the top (default
    /// [`LOG_DECADES`]); `Some(f64::INFINITY)` shows every curve down to its lowest value.
    pub y_log_decades: Option<f64>,
}

/// Decades a log axis shows below its top by default.
pub const LOG_DECADES: f64 = 12.0;

impl Chart {
    fn y_of(&self, y: f64) -> Option<f64> {
        if !y.is_finite() {
            return None;
        }
        if self.y_log {
            (y > 0.0).then(|| y.log10())
        } else {
            Some(y)
        }
    }

    fn x_in(&self, x: f64) -> bool {
        x.is_finite() && self.x_range.is_none_or(|(lo, hi)| (lo..=hi).contains(&x))
    }

    /// The drawn curves in plot coordinates (y as plotted: log10 on a log axis), each densely
    /// resampled so that a segment between two far points still counts where it runs.
    fn drawn_points(&self, x: (f64, f64), y: (f64, f64)) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let norm = |(px, py): (f64, f64)| ((px - x.0) / (x.1 - x.0), (py - y.0) / (y.1 - y.0));
        for l in &self.lines {
            let pts: Vec<(f64, f64)> = l
                .points
                .iter()
                .filter(|(px, _)| self.x_in(*px))
                .filter_map(|&(px, py)| self.y_of(py).map(|py| norm((px, py.max(y.0)))))
                .collect();
            for w in pts.windows(2) {
                for k in 0..16 {
                    let f = k as f64 / 16.0;
                    out.push((
                        w[0].0 + f * (w[1].0 - w[0].0),
                        w[0].1 + f * (w[1].1 - w[0].1),
                    ));
                }
            }
            out.extend(pts.last().copied());
        }
        out
    }

    /// Where the legend goes, and the y range (plot units) with the headroom it may need, for
    /// a plot of `width` x `height` pixels.
    fn place_legend(
        &self,
        y: (f64, f64),
        x: (f64, f64),
        width: f64,
        height: f64,
    ) -> (LegendAt, (f64, f64)) {
        let labels: Vec<&str> = self
            .lines
            .iter()
            .map(|l| l.label.as_str())
            .chain(self.bars.iter().map(|b| b.label.as_str()))
            .filter(|l| !l.is_empty())
            .collect();
        if self.legend != LegendAt::Auto || labels.is_empty() {
            return (self.legend, y);
        }
        let plot_w = (width - Y_LABEL_AREA_PX - 2.0 * MARGIN_PX).max(1.0);
        let plot_h = (height - CAPTION_PX - X_LABEL_AREA_PX - 2.0 * MARGIN_PX).max(1.0);
        let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
        let b = LegendBox {
            w: ((LEGEND_PAD_PX + chars * LEGEND_CHAR_PX) / plot_w).min(1.0),
            h: ((labels.len() as f64 * LEGEND_ROW_PX + 12.0) / plot_h).min(0.9),
        };
        let pts = self.drawn_points(x, y);
        let bars_top = self.bars.as_ref().map(|bars| {
            let top = bars.counts.iter().copied().fold(0.0, f64::max);
            (top - y.0) / (y.1 - y.0)
        });
        for corner in [
            LegendAt::UpperRight,
            LegendAt::UpperLeft,
            LegendAt::LowerRight,
            LegendAt::LowerLeft,
        ] {
            let (x0, x1, y0, y1) = b.rect(corner);
            let hit = pts
                .iter()
                .any(|&(px, py)| (x0..=x1).contains(&px) && (y0..=y1).contains(&py))
                || bars_top.is_some_and(|t| y0 < t);
            if !hit {
                return (corner, y);
            }
        }
        // Headroom: the data keep the lower 1 - h (and a little) of the plot.
        let top = pts
            .iter()
            .map(|p| p.1)
            .fold(0.0, f64::max)
            .max(bars_top.unwrap_or(0.0));
        let data_top = y.0 + top * (y.1 - y.0);
        let span = (data_top - y.0) / (1.0 - b.h - 0.04).max(0.1);
        (LegendAt::UpperRight, (y.0, y.0 + span.max(y.1 - y.0)))
    }

    /// The x and y ranges the chart is drawn over, in plot units (log10 of y on a log axis),
    /// before any legend headroom.
    pub fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs: Vec<f64> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        for l in &self.lines {
            for &(x, y) in &l.points {
                if let (true, Some(y)) = (self.x_in(x), self.y_of(y)) {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
        if let Some(b) = &self.bars {
            xs.extend(b.edges.iter().copied().filter(|v| v.is_finite()));
            ys.push(0.0);
            ys.extend(b.counts.iter().copied().filter(|v| v.is_finite()));
        }
        let span = |v: &[f64], pad: f64| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !lo.is_finite() || !hi.is_finite() {
                return (0.0, 1.0);
            }
            if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
                let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                return (lo - d, hi + d);
            }
            let d = pad * (hi - lo);
            (lo - d, hi + d)
        };
        let markers = self.lines.iter().any(|l| l.markers);
        let x = self
            .x_range
            .unwrap_or_else(|| span(&xs, if markers { 0.02 } else { 0.0 }));
        let y = match self.y_range {
            Some((lo, hi)) => match (self.y_of(lo), self.y_of(hi)) {
                (Some(lo), Some(hi)) => (lo, hi),
                _ => span(&ys, 0.05),
            },
            None => span(&ys, 0.05),
        };
        // A log axis shows at most `y_log_decades` decades below its top.
        let y = if self.y_log && self.y_range.is_none() {
            (
                y.0.max(y.1 - self.y_log_decades.unwrap_or(LOG_DECADES)),
                y.1,
            )
        } else {
            y
        };
        (x, y)
    }
}

/// Renders `charts` stacked top to bottom into a PNG of `width` x `height` pixels.
pub fn render(path: &Path, width: u32, height: u32, charts: &[Chart]) -> Result<()> {
    ensure_font(path)?;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| OfflineError::Plot {
        path: path.to_owned(),
        message: e.to_string(),
    };
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((charts.len().max(1), 1));
    for (chart, area) in charts.iter().zip(panels.iter()) {
        draw_chart(chart, area).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    drop(root);
    let len = std::fs::metadata(path)
        .map_err(OfflineError::write(path))?
        .len();
    if len == 0 {
        return Err(err(&"the file was written empty"));
    }
    Ok(())
}

/// Renders `charts` as [`render`] does into an RGB buffer of `width` x `height` pixels (3
/// bytes a pixel, rows top to bottom) instead of a file: what a test can inspect.
pub fn render_rgb(width: u32, height: u32, charts: &[Chart]) -> Result<Vec<u8>> {
    let here = Path::new("(buffer)");
    ensure_font(here)?;
    let err = |e: &dyn std::fmt::Display| OfflineError::Plot {
        path: here.to_owned(),
        message: e.to_string(),
    };
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = root.split_evenly((charts.len().max(1), 1));
        for (chart, area) in charts.iter().zip(panels.iter()) {
            draw_chart(chart, area).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}

type AreaError<'a> = DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

fn draw_chart<'a>(
    chart: &Chart,
    area: &DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
) -> std::result::Result<(), AreaError<'a>> {
    let ((x0, x1), y) = chart.ranges();
    let (w, h) = area.dim_in_pixel();
    let (legend, (y0, y1)) = chart.place_legend(y, (x0, x1), f64::from(w), f64::from(h));
    let mut c = ChartBuilder::on(area)
        .caption(&chart.title, (FAMILY, 24))
        .margin(16)
        .x_label_area_size(52)
        .y_label_area_size(96)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let y_log = chart.y_log;
    let y_ticks = TickFormat::for_range(y0, y1);
    let y_fmt = move |v: &f64| {
        if y_log {
            format!("{:.0e}", 10f64.powf(*v))
        } else {
            y_ticks.format(*v)
        }
    };
    let x_ticks = TickFormat::for_range(x0, x1);
    let x_fmt = move |v: &f64| x_ticks.format(*v);
    c.configure_mesh()
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .axis_desc_style((FAMILY, 20))
        .label_style((FAMILY, 16))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let mut labelled = false;
    if let Some(b) = &chart.bars {
        let color = PALETTE[0];
        let rects = b
            .counts
            .iter()
            .enumerate()
            .filter(|(i, _)| i + 1 < b.edges.len())
            .map(|(i, &n)| {
                Rectangle::new(
                    [(b.edges[i], 0.0), (b.edges[i + 1], n)],
                    color.mix(0.6).filled(),
                )
            });
        let s = c.draw_series(rects)?;
        if !b.label.is_empty() {
            labelled = true;
            s.label(b.label.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], color.mix(0.6).filled())
            });
        }
    }
    for l in &chart.lines {
        draw_line(&mut c, chart, l, y0, &mut labelled)?;
    }
    if labelled {
        let pos = match legend {
            LegendAt::UpperRight | LegendAt::Auto => SeriesLabelPosition::UpperRight,
            LegendAt::UpperLeft => SeriesLabelPosition::UpperLeft,
            LegendAt::LowerRight => SeriesLabelPosition::LowerRight,
            LegendAt::LowerLeft => SeriesLabelPosition::LowerLeft,
        };
        c.configure_series_labels()
            .position(pos)
            .label_font((FAMILY, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// Draws one curve `l` of `chart` on `c`: its points within the x range, floored at `y0`, its
/// legend entry (then `labelled` is set) and its markers.
fn draw_line<'a>(
    c: &mut ChartContext<'_, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    chart: &Chart,
    l: &Line,
    y0: f64,
    labelled: &mut bool,
) -> std::result::Result<(), AreaError<'a>> {
    let pts: Vec<(f64, f64)> = l
        .points
        .iter()
        .filter(|(x, _)| chart.x_in(*x))
        .filter_map(|&(x, y)| chart.y_of(y).map(|y| (x, y.max(y0))))
        .collect();
    let style = ShapeStyle::from(&l.color).stroke_width(2);
    // A solid curve is drawn segment by segment: plotters joins the segments of one wide
    // path with mitres, and a noisy curve's sharp turns would throw spikes far outside
    // the plot area.
    let anno = if l.dashed {
        c.draw_series(DashedLineSeries::new(pts.clone(), 10, 6, style))?
    } else {
        c.draw_series(
            pts.windows(2)
                .map(|s| PathElement::new(vec![s[0], s[1]], style)),
        )?
    };
    if !l.label.is_empty() {
        *labelled = true;
        let color = l.color;
        let dashed = l.dashed;
        anno.label(l.label.as_str()).legend(move |(x, y)| {
            let style = ShapeStyle::from(&color).stroke_width(2);
            if dashed {
                PathElement::new(vec![(x, y), (x + 8, y)], style)
            } else {
                PathElement::new(vec![(x, y), (x + 20, y)], style)
            }
        });
    }
    if l.markers {
        let color = l.color;
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    Ok(())
}

/// One format for every tick label of an axis, so the labels never switch format mid-axis:
/// plain decimals with as many places as the tick step needs when the axis' magnitude is
/// moderate (1e-3 .. 1e5), otherwise scientific with the same mantissa places throughout.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TickFormat {
    scientific: bool,
    decimals: usize,
}

impl TickFormat {
    /// The format for an axis over `lo .. hi` (about ten ticks).
    fn for_range(lo: f64, hi: f64) -> TickFormat {
        let big = lo.abs().max(hi.abs());
        let step = ((hi - lo) / 10.0).abs();
        if !(big.is_finite() && step.is_finite()) || step == 0.0 {
            return TickFormat {
                scientific: false,
                decimals: 2,
            };
        }
        if (1e-3..1e5).contains(&big) {
            let places = (-step.log10().floor()).max(0.0) as usize;
            TickFormat {
                scientific: false,
                decimals: places.min(8),
            }
        } else {
            let places = (big.log10().floor() - step.log10().floor()).max(0.0) as usize;
            TickFormat {
                scientific: true,
                decimals: places.min(6),
            }
        }
    }

    fn format(self, v: f64) -> String {
        if v.abs() < 1e-300 {
            return "0".into();
        }
        if self.scientific {
            format!("{v:.*e}", self.decimals)
        } else {
            format!("{v:.*}", self.decimals)
        }
    }
}

/// A tick label: plain decimals for moderate magnitudes, scientific otherwise.
#[cfg(test)]
fn short(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // One axis, one format: 0.0005 .. 0.0035 in steps of 0.0005 reads as 0.0005, 0.0010, ...
    // (never "5.0e-4" beside "0.001").
    #[test]
    fn tick_labels_of_one_axis_share_a_format() {
        let f = TickFormat::for_range(0.0004, 0.0036);
        let labels: Vec<String> = (1..=7).map(|i| f.format(i as f64 * 0.0005)).collect();
        assert_eq!(labels[0], "0.0005");
        assert_eq!(labels[1], "0.0010");
        assert!(labels.iter().all(|l| !l.contains('e')), "{labels:?}");
        let g = TickFormat::for_range(1e-7, 9e-7);
        assert!(g.format(5e-7).contains('e') && g.format(1e-7).contains('e'));
        assert_eq!(TickFormat::for_range(0.0, 12.0).format(4.0), "4");
    }

    #[test]
    fn legend_avoids_the_curves() {
        // A line along the top from left to right: neither upper corner is free, so the
        // legend goes to a lower one.
        let chart = Chart {
            lines: vec![Line::new(
                "a curve",
                vec![(0.0, 1.0), (1.0, 1.0), (1.0, 0.9)],
                0,
            )],
            ..Chart::default()
        };
        let (x, y) = chart.ranges();
        let (at, y2) = chart.place_legend(y, x, 1200.0, 720.0);
        assert!(
            matches!(at, LegendAt::LowerLeft | LegendAt::LowerRight),
            "{at:?}"
        );
        assert_eq!(y2, y);
        // Curves everywhere: headroom above the data.
        let chart = Chart {
            lines: vec![
                Line::new("top", vec![(0.0, 1.0), (1.0, 1.0)], 0),
                Line::new("bottom", vec![(0.0, 0.0), (1.0, 0.0)], 1),
            ],
            ..Chart::default()
        };
        let (x, y) = chart.ranges();
        let (at, y2) = chart.place_legend(y, x, 1200.0, 720.0);
        assert_eq!(at, LegendAt::UpperRight);
        assert!(y2.1 > y.1 + 0.05, "{y:?} {y2:?}");
    }

    #[test]
    fn tick_labels() {
        assert_eq!(short(0.0), "0");
        assert_eq!(short(0.25), "0.25");
        assert_eq!(short(12.0), "12");
        assert_eq!(short(2.5e-5), "2.5e-5");
    }
}
