//! Figures as files: a [`Figure`] is a stack of [`Panel`]s sharing one x axis, drawn to PNG
//! or SVG with plotters. This crate knows nothing of runs: `hil plot` turns a run directory
//! into figures, this crate only draws them. The only crate that links plotters.
//!
//! The font is embedded (DejaVu Sans, `fonts/`), so PNGs render the same on a machine with
//! no fonts installed. SVG text names the `sans-serif` family and is laid out with the same
//! font's metrics.
#![warn(missing_docs)]

mod heatmap;
mod html;

pub use heatmap::{ColorScale, Facet, Heatmap};
pub use html::{IndexPage, IndexTable, index_html};

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The embedded font every figure is drawn with.
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
/// The family name figures ask for (registered to [`FONT`]).
pub(crate) const FAMILY: &str = "sans-serif";

/// Colours of series, in order: the ten of matplotlib's `tab10`, told apart by most
/// colour-blind readers and in greyscale print by their line style.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// Output file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Raster, for reports and READMEs.
    Png,
    /// Vector, for papers.
    Svg,
}

impl Format {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// How a y axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Base-10 logarithmic; values <= 0 are left out.
    Log,
}

/// The shared x axis of a figure.
#[derive(Debug, Clone, PartialEq)]
pub enum XAxis {
    /// Linear, labelled (e.g. `time [s]`).
    Linear(String),
    /// Percentiles as HdrHistogram's plotter draws them: x values are quantiles q in
    /// [0, 1), placed at log10(1 / (1 - q)) so 90 %, 99 %, 99.9 % ... are equally spaced.
    Percentile,
}

/// How a series is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stroke {
    /// A solid line.
    #[default]
    Solid,
    /// A dashed line (references, commands, other runs).
    Dashed,
    /// Dots at the points, not joined (events).
    Points,
}

/// One series of a panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend entry; `None` leaves it out of the legend.
    pub label: Option<String>,
    /// X values (time [s], or quantiles on a [`XAxis::Percentile`] axis).
    pub x: Vec<f64>,
    /// Y values, as many as `x`; non-finite points break the line.
    pub y: Vec<f64>,
    /// Index into [`PALETTE`] (wraps); `None`: black.
    pub color: Option<usize>,
    /// Line style.
    pub stroke: Stroke,
    /// Stroke width [px].
    pub width: u32,
}

/// A horizontal line across a panel (a limit, a target).
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Its y value.
    pub y: f64,
    /// Legend entry; `None` leaves it out.
    pub label: Option<String>,
}

/// One plot area of a figure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Y axis label, with its unit (`alpha [deg]`).
    pub y_label: String,
    /// Y axis mapping.
    pub y_scale: Scale,
    /// Series, drawn in order.
    pub series: Vec<Series>,
    /// Horizontal lines (drawn red, dotted).
    pub h_lines: Vec<HLine>,
    /// When set, y values are indices into these names (a timeline of events by kind):
    /// the axis shows the names.
    pub categories: Vec<String>,
    /// A note drawn in the panel's corner when it has nothing to show, or says more.
    pub note: Option<String>,
    /// This panel's x axis, when not the figure's (a latency figure puts distributions
    /// over percentiles above timelines over time). Panels on the same axis share its
    /// range, so time lines up.
    pub x_axis: Option<XAxis>,
}

impl Panel {
    fn axis<'a>(&'a self, fig: &'a Figure) -> &'a XAxis {
        self.x_axis.as_ref().unwrap_or(&fig.x_axis)
    }
}

/// A stack of panels over one x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title at the top.
    pub title: String,
    /// The x axis of every panel that does not name its own.
    pub x_axis: XAxis,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Vertical marks across every panel `(x, label)` (e.g. damage times); the label is
    /// written in the top panel.
    pub v_marks: Vec<(f64, String)>,
    /// Width [px].
    pub width_px: u32,
    /// Height of one panel [px].
    pub panel_height_px: u32,
}

impl Figure {
    /// An empty figure of the usual size: 1200 px wide, 280 px a panel.
    pub fn new(title: impl Into<String>, x_axis: XAxis) -> Self {
        Self {
            title: title.into(),
            x_axis,
            panels: Vec::new(),
            v_marks: Vec::new(),
            width_px: 1200,
            panel_height_px: 280,
        }
    }

    /// Size of the drawing `(width, height)` [px].
    pub fn size_px(&self) -> (u32, u32) {
        (
            self.width_px,
            TITLE_PX + self.panel_height_px * self.panels.len().max(1) as u32,
        )
    }
}

/// Height of the figure's title band [px].
pub(crate) const TITLE_PX: u32 = 40;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The figure has no panel.
    #[error("{path}: the figure has no panel")]
    Empty {
        /// The file it was to be written to.
        path: PathBuf,
    },
    /// plotters failed to draw or to write the file.
    #[error("{path}: {message}")]
    Draw {
        /// The file being written.
        path: PathBuf,
        /// What plotters said.
        message: String,
    },
}

/// What plotters said when drawing failed (its errors are generic over the backend, so
/// the message is what is kept).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(pub String);

/// Any plotters error as a [`DrawError`].
pub(crate) fn de(e: impl std::fmt::Display) -> DrawError {
    DrawError(e.to_string())
}

/// Something this crate draws: a [`Figure`] of panels or a [`Heatmap`].
pub trait Drawing {
    /// Size of the drawing [px].
    fn size_px(&self) -> (u32, u32);
    /// Nothing to draw (no panel, no cell).
    fn is_empty(&self) -> bool;
    /// Draw onto `root`, whatever the backend.
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>;
}

impl Drawing for Figure {
    fn size_px(&self) -> (u32, u32) {
        Figure::size_px(self)
    }
    fn is_empty(&self) -> bool {
        self.panels.is_empty()
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        draw(self, root)
    }
}

/// Draw `drawing` into `path` (its extension is not checked: `format` decides).
pub fn render<D: Drawing>(drawing: &D, path: &Path, format: Format) -> Result<(), RenderError> {
    if drawing.is_empty() {
        return Err(RenderError::Empty {
            path: path.to_path_buf(),
        });
    }
    register_font();
    let size = drawing.size_px();
    let err = |e: DrawError| RenderError::Draw {
        path: path.to_path_buf(),
        message: e.0,
    };
    match format {
        Format::Png => {
            let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                drawing.draw_on(&root).map_err(err)?;
                root.present().map_err(|e| err(de(e)))?;
            }
            write_png(path, size, &rgb).map_err(|e| err(de(e)))
        }
        Format::Svg => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            drawing.draw_on(&root).map_err(err)?;
            root.present().map_err(|e| err(de(e)))
        }
    }
}

/// Encode an RGB buffer as an 8-bit PNG file.
pub(crate) fn write_png(
    path: &Path,
    (w, h): (u32, u32),
    rgb: &[u8],
) -> Result<(), png::EncodingError> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut e = png::Encoder::new(file, w, h);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut writer = e.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

pub(crate) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The embedded file is a valid TrueType font (checked by this crate's tests), so
        // registration cannot fail; if it ever did, text would be missing, not the figure.
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let _ = plotters::style::register_font(FAMILY, style, FONT);
        }
    });
}

pub(crate) fn text(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

fn colour(i: Option<usize>) -> RGBColor {
    match i {
        Some(i) => {
            let (r, g, b) = PALETTE[i % PALETTE.len()];
            RGBColor(r, g, b)
        }
        None => BLACK,
    }
}

fn draw<DB: DrawingBackend>(fig: &Figure, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
    root.fill(&WHITE).map_err(de)?;
    let (top, rest) = root.split_vertically(TITLE_PX);
    top.titled(&fig.title, (FAMILY, 22.0, FontStyle::Bold).into_font())
        .map_err(de)?;
    let areas = rest.split_evenly((fig.panels.len(), 1));
    // One width for every y label area, so the panels' time axes line up.
    let y_area = if fig.panels.iter().any(|p| !p.categories.is_empty()) {
        170
    } else {
        78
    };
    for (i, (panel, area)) in fig.panels.iter().zip(&areas).enumerate() {
        let axis = panel.axis(fig);
        // The axis is labelled under the last panel of a run of panels sharing it.
        let labelled = fig.panels.get(i + 1).is_none_or(|n| n.axis(fig) != axis);
        let first_on_axis = fig.panels[..i].iter().all(|p| p.axis(fig) != axis);
        draw_panel(
            fig,
            panel,
            area,
            x_range(fig, axis),
            first_on_axis,
            labelled,
            y_area,
        )?;
    }
    Ok(())
}

/// Where a figure's x value is drawn.
fn x_of(axis: &XAxis, x: f64) -> f64 {
    match axis {
        XAxis::Linear(_) => x,
        XAxis::Percentile => (1.0 / (1.0 - x.clamp(0.0, 1.0 - 1e-9))).log10(),
    }
}

/// The range of `axis` over every panel of `fig` on it.
fn x_range(fig: &Figure, axis: &XAxis) -> Range<f64> {
    let xs = fig
        .panels
        .iter()
        .filter(|p| p.axis(fig) == axis)
        .flat_map(|p| &p.series)
        .flat_map(|s| &s.x)
        .map(|x| x_of(axis, *x))
        .filter(|x| x.is_finite());
    let (lo, hi) = min_max(xs).unwrap_or((0.0, 1.0));
    match axis {
        // From 0 % to just past the data's last quantile; ticks at whole "nines".
        XAxis::Percentile => 0.0..(hi * 1.02).max(1.0),
        XAxis::Linear(_) if hi > lo => lo..hi,
        XAxis::Linear(_) => lo - 0.5..lo + 0.5,
    }
}

fn min_max(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
    })
}

fn y_range(panel: &Panel) -> Range<f64> {
    if !panel.categories.is_empty() {
        return -0.5..panel.categories.len() as f64 - 0.5;
    }
    let log = panel.y_scale == Scale::Log;
    let ys = panel
        .series
        .iter()
        .flat_map(|s| &s.y)
        .copied()
        .chain(panel.h_lines.iter().map(|h| h.y))
        .filter(|y| y.is_finite() && (!log || *y > 0.0));
    let Some((lo, hi)) = min_max(ys) else {
        return if log { 1.0..10.0 } else { -1.0..1.0 };
    };
    if log {
        // Whole decades, so the axis shows 10^n ticks.
        let (a, b) = (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        );
        10f64.powf(a)..10f64.powf(b)
    } else {
        let pad = if hi > lo {
            0.06 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        lo - pad..hi + pad
    }
}

fn draw_panel<DB: DrawingBackend>(
    fig: &Figure,
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
    x: Range<f64>,
    first: bool,
    last: bool,
    y_area: u32,
) -> Result<(), DrawError> {
    let mut b = ChartBuilder::on(area);
    b.margin_left(10)
        .margin_right(40)
        .margin_top(6)
        .caption(&panel.title, text(16.0))
        .x_label_area_size(if last { 44 } else { 22 })
        .y_label_area_size(y_area);
    let y = y_range(panel);
    match panel.y_scale {
        Scale::Log if panel.categories.is_empty() => {
            let chart = b.build_cartesian_2d(x, y.log_scale()).map_err(de)?;
            fill(fig, panel, chart, first, last)
        }
        _ => {
            let chart = b.build_cartesian_2d(x, y).map_err(de)?;
            fill(fig, panel, chart, first, last)
        }
    }
}

/// Keep at most about `2 * buckets` points of a line: each bucket's first, minimum and
/// maximum, so spikes survive (a deadline miss of one frame must still show).
fn decimate(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 3 * buckets {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(3 * buckets + 1);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let mut idx = [start, lo, hi];
        idx.sort_unstable();
        for (k, i) in idx.iter().enumerate() {
            if k == 0 || *i != idx[k - 1] {
                out.push((x[*i], y[*i]));
            }
        }
    }
    if let Some(last) = out.last()
        && last.0 != x[n - 1]
    {
        out.push((x[n - 1], y[n - 1]));
    }
    out
}

/// Runs of consecutive drawable points (a non-finite or, on a log axis, non-positive
/// value ends a run).
fn segments(points: Vec<(f64, f64)>, log: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() && (!log || y > 0.0) {
            if let Some(s) = out.last_mut() {
                s.push((x, y));
            }
        } else if out.last().is_some_and(|s| !s.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn percentile_label(v: f64) -> String {
    let n = v.round();
    if (v - n).abs() > 1e-6 || n < 0.0 {
        return String::new();
    }
    if n == 0.0 {
        return "0%".into();
    }
    // 1 - 10^-n as a percentage: 90%, 99%, 99.9%, ...
    let nines = n as usize;
    if nines <= 2 {
        format!("{}%", 100 - 10usize.pow(3 - nines as u32) / 10)
    } else {
        format!("99.{}%", "9".repeat(nines - 2))
    }
}

/// A panel's chart, whatever its y axis (linear or log).
type Chart<'a, DB, Y> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>;

/// Draw a panel into its chart: the mesh, the series, the limits and marks, the note and
/// the legend, in that order (later ones on top).
fn fill<'a, DB, Y>(
    fig: &Figure,
    panel: &Panel,
    mut chart: Chart<'a, DB, Y>,
    first: bool,
    last: bool,
) -> Result<(), DrawError>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    mesh(fig, panel, &mut chart, last)?;
    let mut labelled = series(fig, panel, &mut chart)?;
    labelled |= limits_and_marks(fig, panel, &mut chart, first)?;
    let x_axis = panel.axis(fig);
    if labelled {
        chart
            .configure_series_labels()
            // Distributions rise to the right: their legend goes left.
            .position(match x_axis {
                XAxis::Percentile => SeriesLabelPosition::UpperLeft,
                XAxis::Linear(_) => SeriesLabelPosition::UpperRight,
            })
            .label_font(text(12.0))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(de)?;
    }
    Ok(())
}

/// The grid, the ticks and their labels (the x description under the last panel only).
fn mesh<'a, DB, Y>(
    fig: &Figure,
    panel: &Panel,
    chart: &mut Chart<'a, DB, Y>,
    last: bool,
) -> Result<(), DrawError>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let log = panel.y_scale == Scale::Log && panel.categories.is_empty();
    let x_axis = panel.axis(fig);
    let x_fmt = |v: &f64| match x_axis {
        XAxis::Percentile => percentile_label(*v),
        XAxis::Linear(_) => format!("{}", (v * 1000.0).round() / 1000.0),
    };
    let cats = &panel.categories;
    let y_fmt = |v: &f64| {
        if cats.is_empty() {
            if log {
                format_log_tick(*v)
            } else {
                format!("{}", (v * 1e4).round() / 1e4)
            }
        } else {
            let n = v.round();
            if (v - n).abs() < 1e-6 && n >= 0.0 {
                cats.get(n as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        }
    };
    let x_range = chart.x_range();
    let mut mesh = chart.configure_mesh();
    mesh.label_style(text(13.0))
        .axis_desc_style(text(14.0))
        .y_desc(&panel.y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(235, 235, 235));
    if let XAxis::Percentile = x_axis {
        mesh.x_labels(x_range.end.floor() as usize + 1);
    }
    if !cats.is_empty() {
        mesh.y_labels(cats.len() * 2 + 1);
    }
    if last {
        mesh.x_desc(match x_axis {
            XAxis::Linear(l) => l.as_str(),
            XAxis::Percentile => "percentile",
        });
    }
    mesh.draw().map_err(de)
}

/// The panel's series (decimated lines, dashes or points); whether any has a label.
fn series<'a, DB, Y>(
    fig: &Figure,
    panel: &Panel,
    chart: &mut Chart<'a, DB, Y>,
) -> Result<bool, DrawError>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let log = panel.y_scale == Scale::Log && panel.categories.is_empty();
    let x_axis = panel.axis(fig);
    let width = fig.width_px as usize;
    let mut labelled = false;
    for s in &panel.series {
        let c = colour(s.color);
        let style = c.stroke_width(s.width.max(1));
        let xs: Vec<f64> = s.x.iter().map(|x| x_of(x_axis, *x)).collect();
        let points = match s.stroke {
            Stroke::Points => xs.iter().copied().zip(s.y.iter().copied()).collect(),
            _ => decimate(&xs, &s.y, width),
        };
        let mut first_segment = true;
        for seg in segments(points, log) {
            let anno = match s.stroke {
                Stroke::Solid => chart.draw_series(LineSeries::new(seg, style)).map_err(de)?,
                Stroke::Dashed => chart
                    .draw_series(DashedLineSeries::new(seg, 8, 5, style))
                    .map_err(de)?,
                Stroke::Points => chart
                    .draw_series(seg.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                    .map_err(de)?,
            };
            if first_segment && let Some(l) = &s.label {
                labelled = true;
                let stroke = s.stroke;
                anno.label(l.clone()).legend(move |(x, y)| match stroke {
                    Stroke::Points => Circle::new((x + 10, y), 3, c.filled()).into_dyn(),
                    _ => PathElement::new([(x, y), (x + 20, y)], style).into_dyn(),
                });
            }
            first_segment = false;
        }
    }
    Ok(labelled)
}

/// The horizontal limits, the figure's vertical marks (labelled on its first panel) and
/// the panel's note; whether a limit has a label.
fn limits_and_marks<'a, DB, Y>(
    fig: &Figure,
    panel: &Panel,
    chart: &mut Chart<'a, DB, Y>,
    first: bool,
) -> Result<bool, DrawError>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let x_axis = panel.axis(fig);
    let (x_range, y_range) = (chart.x_range(), chart.y_range());
    let mut labelled = false;
    let red = RGBColor(200, 30, 30);
    for h in &panel.h_lines {
        let anno = chart
            .draw_series(DashedLineSeries::new(
                [(x_range.start, h.y), (x_range.end, h.y)],
                3,
                4,
                red.stroke_width(1),
            ))
            .map_err(de)?;
        if let Some(l) = &h.label {
            labelled = true;
            anno.label(l.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], red.stroke_width(1)));
        }
    }
    let grey = RGBColor(90, 90, 90);
    let marks = match x_axis {
        XAxis::Linear(_) => &fig.v_marks[..],
        XAxis::Percentile => &[],
    };
    for (x, label) in marks {
        let x = *x;
        chart
            .draw_series(DashedLineSeries::new(
                [(x, y_range.start), (x, y_range.end)],
                6,
                4,
                grey.stroke_width(2),
            ))
            .map_err(de)?;
        if first {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(" {label}"),
                    (x, y_range.end),
                    text(13.0).color(&grey),
                )))
                .map_err(de)?;
        }
    }
    if let Some(note) = &panel.note {
        chart
            .draw_series(std::iter::once(Text::new(
                format!("  {note}"),
                (x_range.start, y_range.end),
                text(13.0).color(&grey),
            )))
            .map_err(de)?;
    }
    Ok(labelled)
}

/// A log axis tick: powers of ten in full, the ticks between them left blank.
fn format_log_tick(v: f64) -> String {
    if v <= 0.0 {
        return String::new();
    }
    let l = v.log10();
    if (l - l.round()).abs() > 1e-9 {
        return String::new();
    }
    let n = l.round() as i32;
    match n {
        -3..=-1 => format!("{:.*}", (-n) as usize, v),
        0..=5 => format!("{}", v.round()),
        _ => format!("1e{n}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_parses() {
        assert!(plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    }

    #[test]
    fn percentile_ticks_name_the_nines() {
        let labels: Vec<String> = (0..6).map(|n| percentile_label(n as f64)).collect();
        assert_eq!(labels, ["0%", "90%", "99%", "99.9%", "99.99%", "99.999%"]);
        assert_eq!(percentile_label(0.5), "");
        assert!((x_of(&XAxis::Percentile, 0.99) - 2.0).abs() < 1e-9);
    }

    /// A one-frame spike in 15000 frames survives the thinning to ~2 points a pixel.
    #[test]
    fn decimation_keeps_spikes_and_ends() {
        let x: Vec<f64> = (0..15000).map(|i| i as f64 * 1e-3).collect();
        let mut y = vec![0.0; 15000];
        y[7001] = 5.0;
        y[9000] = -3.0;
        let d = decimate(&x, &y, 1200);
        assert!(d.len() < 4000, "{}", d.len());
        assert!(d.contains(&(x[7001], 5.0)) && d.contains(&(x[9000], -3.0)));
        assert_eq!(d.first(), Some(&(0.0, 0.0)));
        assert_eq!(d.last().map(|p| p.0), Some(x[14999]));
    }

    #[test]
    fn non_finite_points_break_lines() {
        let s = segments(
            vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)],
            false,
        );
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
        let s = segments(vec![(0.0, 1.0), (1.0, 0.0), (2.0, 2.0)], true);
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn an_empty_figure_is_refused_with_its_file() {
        let f = Figure::new("t", XAxis::Linear("time [s]".into()));
        let e = render(&f, Path::new("/tmp/x.png"), Format::Png).unwrap_err();
        assert!(e.to_string().contains("/tmp/x.png"));
    }
}
