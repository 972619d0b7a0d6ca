//! Maps over two axes: one grid of coloured cells per facet, side by side (e.g. networks
//! on and off), a colour bar, and each cell's value written in it.

use crate::{FAMILY, TITLE_PX, text};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

/// How cell values become colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorScale {
    /// Viridis from `lo` (dark) to `hi` (yellow); values outside are clamped.
    Sequential {
        /// Value of the darkest colour.
        lo: f64,
        /// Value of the brightest colour.
        hi: f64,
        /// Map log10 of the value (for errors spanning decades); `lo` > 0.
        log: bool,
    },
    /// A pass fraction in [0, 1]: red (0) through yellow to green (1).
    PassFraction,
}

impl ColorScale {
    fn colour(&self, v: f64) -> RGBColor {
        match *self {
            ColorScale::Sequential { lo, hi, log } => {
                let (v, lo, hi) = if log {
                    (v.max(lo).log10(), lo.log10(), hi.log10())
                } else {
                    (v, lo, hi)
                };
                let t = if hi > lo {
                    ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                ViridisRGB.get_color_normalized(t, 0.0, 1.0)
            }
            ColorScale::PassFraction => {
                let t = v.clamp(0.0, 1.0);
                // red (215, 48, 39) -> yellow (254, 224, 139) -> green (26, 152, 80)
                let lerp =
                    |a: u8, b: u8, s: f64| (a as f64 + (b as f64 - a as f64) * s).round() as u8;
                if t < 0.5 {
                    let s = t / 0.5;
                    RGBColor(lerp(215, 254, s), lerp(48, 224, s), lerp(39, 139, s))
                } else {
                    let s = (t - 0.5) / 0.5;
                    RGBColor(lerp(254, 26, s), lerp(224, 152, s), lerp(139, 80, s))
                }
            }
        }
    }

    fn range(&self) -> (f64, f64) {
        match *self {
            ColorScale::Sequential { lo, hi, .. } => (lo, hi),
            ColorScale::PassFraction => (0.0, 1.0),
        }
    }
}

/// One map of a heatmap figure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Facet {
    /// Its title (`controller.nn = on`).
    pub title: String,
    /// Cell values, `cells[y][x]`; `None`: no run there.
    pub cells: Vec<Vec<Option<f64>>>,
}

/// Maps of one value over two axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Title at the top.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// The x axis's cell labels, left to right.
    pub x_ticks: Vec<String>,
    /// The y axis's cell labels, bottom to top.
    pub y_ticks: Vec<String>,
    /// The maps, left to right.
    pub facets: Vec<Facet>,
    /// Colours.
    pub scale: ColorScale,
    /// What the colour bar shows, with its unit.
    pub value_label: String,
}

impl Heatmap {
    /// Size of the drawing [px]: about 60 px a cell, at least 420 px a map.
    pub fn size_px(&self) -> (u32, u32) {
        let map_w = (self.x_ticks.len() as u32 * 60 + 150).max(420);
        let map_h = (self.y_ticks.len() as u32 * 40 + 110).max(320);
        (
            map_w * self.facets.len().max(1) as u32 + 150,
            TITLE_PX + map_h,
        )
    }
}

impl crate::Drawing for Heatmap {
    fn size_px(&self) -> (u32, u32) {
        Heatmap::size_px(self)
    }
    fn is_empty(&self) -> bool {
        self.facets.is_empty() || self.x_ticks.is_empty() || self.y_ticks.is_empty()
    }
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), crate::DrawError> {
        draw(self, root)
    }
}

fn label(ticks: &[String], v: f64) -> String {
    let n = v.round();
    if (v - n).abs() < 1e-6 && n >= 0.0 {
        ticks.get(n as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

fn short(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn draw<DB: DrawingBackend>(
    h: &Heatmap,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), crate::DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| crate::de(e);
    root.fill(&WHITE).map_err(e)?;
    let (top, rest) = root.split_vertically(TITLE_PX);
    top.titled(&h.title, (FAMILY, 20.0, FontStyle::Bold).into_font())
        .map_err(e)?;
    let (w, _) = rest.dim_in_pixel();
    let (maps, bar) = rest.split_horizontally(w - 150);
    let (nx, ny) = (h.x_ticks.len(), h.y_ticks.len());
    for (facet, area) in h.facets.iter().zip(maps.split_evenly((1, h.facets.len()))) {
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .caption(&facet.title, text(16.0))
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
            .map_err(e)?;
        let (xt, yt) = (&h.x_ticks, &h.y_ticks);
        let xf = |v: &f64| label(xt, *v);
        let yf = |v: &f64| label(yt, *v);
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style(text(12.0))
            .axis_desc_style(text(14.0))
            .x_desc(&h.x_label)
            .y_desc(&h.y_label)
            .x_labels(nx * 2 + 1)
            .y_labels(ny * 2 + 1)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .draw()
            .map_err(e)?;
        for (y, row) in facet.cells.iter().enumerate() {
            for (x, v) in row.iter().enumerate() {
                let (x0, y0) = (x as f64 - 0.5, y as f64 - 0.5);
                let fill = v.map_or(RGBColor(225, 225, 225), |v| h.scale.colour(v));
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(e)?;
                let luminance =
                    0.299 * fill.0 as f64 + 0.587 * fill.1 as f64 + 0.114 * fill.2 as f64;
                let ink = if luminance < 128.0 { WHITE } else { BLACK };
                let s = v.map_or("-".to_string(), short);
                let style = text(11.0)
                    .color(&ink)
                    .pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    ));
                chart
                    .draw_series(std::iter::once(Text::new(s, (x as f64, y as f64), style)))
                    .map_err(e)?;
            }
        }
    }
    // The colour bar: 50 steps of the scale with its value axis.
    let (lo, hi) = h.scale.range();
    let log = matches!(h.scale, ColorScale::Sequential { log: true, .. });
    let (a, b) = if log {
        (lo.log10(), hi.log10())
    } else {
        (lo, hi)
    };
    let mut c = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(60)
        .caption(&h.value_label, text(13.0))
        .build_cartesian_2d(0.0..1.0, a..b)
        .map_err(e)?;
    let fmt = |v: &f64| {
        if log {
            short(10f64.powf(*v))
        } else {
            short(*v)
        }
    };
    c.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(text(12.0))
        .y_labels(6)
        .y_label_formatter(&fmt)
        .draw()
        .map_err(e)?;
    let steps = 50;
    for k in 0..steps {
        let (v0, v1) = (
            a + (b - a) * k as f64 / steps as f64,
            a + (b - a) * (k + 1) as f64 / steps as f64,
        );
        let v = if log {
            10f64.powf((v0 + v1) / 2.0)
        } else {
            (v0 + v1) / 2.0
        };
        c.draw_series(std::iter::once(Rectangle::new(
            [(0.0, v0), (1.0, v1)],
            h.scale.colour(v).filled(),
        )))
        .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_run_from_the_ends_of_the_scale() {
        let s = ColorScale::PassFraction;
        assert_eq!(s.colour(0.0), RGBColor(215, 48, 39));
        assert_eq!(s.colour(1.0), RGBColor(26, 152, 80));
        let v = ColorScale::Sequential {
            lo: 0.01,
            hi: 1.0,
            log: true,
        };
        assert_eq!(v.colour(0.001), v.colour(0.01), "clamped below");
        assert_ne!(v.colour(0.1), v.colour(1.0));
    }
}
