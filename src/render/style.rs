//! How the pictures look: the embedded font, text and line sizes scaled
//! with the picture, the series palette and marker colours, the terrain
//! colour ramp, and the legends and axes every view shares.
//!
//! Sizes are pixels; colours are 8-bit sRGB. Every view takes its look from
//! here, so the same algorithm has the same colour in every panel.

use super::{DrawError, Drawn};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::OnceLock;

/// The font every label is drawn with, registered as plotters' "sans-serif".
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name labels ask for; SVG viewers fall back to their own
/// sans-serif, the bitmap back-end uses [`FONT`].
pub(crate) const FAMILY: &str = "sans-serif";

/// Register the embedded font once per process.
pub(crate) fn register_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The bytes are a font file compiled in and tested; failure here
        // would be a build defect, and text would then be missing, not wrong.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Sizes shared by the views, scaled with the picture so text stays legible
/// at any size.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ink {
    /// Panel caption height, pixels.
    pub(crate) caption: f64,
    /// Axis description height, pixels.
    pub label: f64,
    /// Tick label height, pixels.
    pub tick: f64,
    /// Legend text height, pixels.
    pub legend: f64,
    /// Path line width, pixels.
    pub line: u32,
    /// Marker size, pixels.
    pub marker: i32,
    /// Bitmap back-end.
    pub raster: bool,
}

impl Ink {
    /// `grid` = (columns, rows) of panels on the picture.
    pub(crate) fn new((w, h): (u32, u32), grid: (u32, u32), raster: bool) -> Ink {
        // One panel of the overview is about 800 x 560 at the default size;
        // the same scale then applies to the panel as to a single view.
        let (pw, ph) = (w as f64 / grid.0 as f64, h as f64 / grid.1 as f64);
        let ph = if grid.1 == 1 && grid.0 > 1 {
            ph * 0.85 // the title takes a larger share of a single row
        } else {
            ph
        };
        let s = (pw / 800.0).min(ph / 560.0).clamp(0.5, 4.0);
        Ink {
            caption: 24.0 * s,
            label: 19.0 * s,
            tick: 16.0 * s,
            legend: 16.0 * s,
            line: (3.0 * s).round().max(1.0) as u32,
            marker: (9.0 * s).round().max(4.0) as i32,
            raster,
        }
    }

    pub(crate) fn font(&self, size: f64) -> TextStyle<'static> {
        (FAMILY, size).into_font().color(&BLACK)
    }
}

/// Colour of the i-th algorithm; avoids the start green and goal magenta.
pub(crate) fn series_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 7] = [
        RGBColor(0, 90, 220),
        RGBColor(230, 110, 0),
        RGBColor(200, 20, 30),
        RGBColor(120, 60, 170),
        RGBColor(0, 160, 170),
        RGBColor(120, 80, 40),
        RGBColor(90, 90, 90),
    ];
    P[i % P.len()]
}

/// The flown track of `dhole track`, in the top and profile views.
pub(crate) const FLOWN: RGBColor = RGBColor(220, 0, 160);

/// A legend swatch, for legends drawn outside a chart's plotting area.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Key {
    /// A path line.
    Line(RGBColor),
    /// The start triangle.
    Start,
    /// The goal square.
    Goal,
    /// An obstacle circle.
    Ring,
    /// Waypoint dots on their legs.
    Waypoint,
    /// A filled area.
    Fill(RGBAColor),
    /// A dashed line.
    Dashed(RGBAColor),
    /// A dot marking points.
    Dot(RGBColor),
    /// A vertical bar marking a distance.
    Bar(RGBColor),
}

/// Width and height of a legend box, pixels.
pub(crate) fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Key, String)],
    k: &Ink,
) -> Result<(i32, i32), DrawError> {
    let font = k.font(k.legend);
    let mut w = 0;
    for (_, text) in entries {
        w = w.max(area.estimate_text_size(text, &font)?.0 as i32);
    }
    let row = (k.legend * 1.35) as i32;
    Ok((w + 48, row * entries.len() as i32 + 12))
}

/// Draw a legend box with its top-left corner at `at` (pixels in `area`).
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    entries: &[(Key, String)],
    k: &Ink,
) -> Drawn {
    let (w, h) = legend_size(area, entries, k)?;
    let (x0, y0) = at;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        WHITE.mix(0.85).filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    let row = (k.legend * 1.35) as i32;
    let font = k.font(k.legend).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    ));
    for (i, (key, text)) in entries.iter().enumerate() {
        let y = y0 + 6 + row * i as i32 + row / 2;
        let x = x0 + 8;
        match *key {
            Key::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 24, y)],
                c.stroke_width(3),
            ))?,
            Key::Start => area.draw(&TriangleMarker::new((x + 12, y), 7, START.filled()))?,
            Key::Goal => area.draw(&Rectangle::new(
                [(x + 6, y - 6), (x + 18, y + 6)],
                GOAL.filled(),
            ))?,
            Key::Ring => area.draw(&Circle::new((x + 12, y), 7, CYLINDER.stroke_width(2)))?,
            Key::Fill(c) => {
                area.draw(&Rectangle::new([(x, y - 6), (x + 24, y + 6)], c.filled()))?
            }
            Key::Dashed(c) => {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 9, y)],
                    c.stroke_width(2),
                ))?;
                area.draw(&PathElement::new(
                    vec![(x + 15, y), (x + 24, y)],
                    c.stroke_width(2),
                ))?;
            }
            Key::Dot(c) => area.draw(&Circle::new((x + 12, y), 5, c.filled()))?,
            Key::Bar(c) => area.draw(&PathElement::new(
                vec![(x + 12, y - 7), (x + 12, y + 7)],
                c.stroke_width(3),
            ))?,
            Key::Waypoint => {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    BLACK.stroke_width(2),
                ))?;
                area.draw(&Circle::new((x + 12, y), 5, WHITE.filled()))?;
                area.draw(&Circle::new((x + 12, y), 5, BLACK.stroke_width(2)))?;
            }
        }
        area.draw(&Text::new(text.clone(), (x + 34, y), font.clone()))?;
    }
    Ok(())
}

/// Start marker colour.
pub(crate) const START: RGBColor = RGBColor(0, 170, 0);
/// Goal marker colour.
pub(crate) const GOAL: RGBColor = RGBColor(220, 0, 220);
/// Obstacle cylinder colour.
pub(crate) const CYLINDER: RGBColor = RGBColor(60, 60, 60);

/// Terrain colour for a height fraction t in [0, 1]: lowland green through
/// tan and brown to a pale summit.
pub(crate) fn terrain_colour(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [70.0, 140.0, 80.0]),
        (0.3, [160.0, 190.0, 110.0]),
        (0.55, [215.0, 185.0, 125.0]),
        (0.8, [160.0, 115.0, 80.0]),
        (1.0, [240.0, 235.0, 230.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let k = STOPS.iter().rposition(|(s, _)| *s <= t).unwrap_or(0);
    let k = k.min(STOPS.len() - 2);
    let (t0, c0) = STOPS[k];
    let (t1, c1) = STOPS[k + 1];
    let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(mix(c0[0], c1[0]), mix(c0[1], c1[1]), mix(c0[2], c1[2]))
}

/// The series legend of a chart, as every view draws it: top right, over a
/// light background.
pub(crate) fn draw_series_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, k: &Ink) -> Drawn
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, k.legend).into_font())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .draw()?;
    Ok(())
}

/// The grid and axes of a chart against distance along the path, with the
/// y axis described by `y_desc` and labelled with `y_decimals` decimals.
pub(crate) fn draw_along_path_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    k: &Ink,
    y_desc: &str,
    y_decimals: usize,
) -> Drawn {
    chart
        .configure_mesh()
        .x_desc("distance along path (m)")
        .y_desc(y_desc)
        .axis_desc_style(k.font(k.label))
        .label_style(k.font(k.tick))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.y_decimals$}"))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    Ok(())
}

/// A (lo, hi) range with a little headroom, never empty.
pub(crate) fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let span = (hi - lo).abs().max(1e-9);
    (lo - span * frac, hi + span * frac)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_parses_and_measures_text() {
        register_font();
        let style = (FAMILY, 20.0).into_font();
        let (w, h) = style.box_size("distance (m)").unwrap();
        assert!(w > 50, "text has width: {w}");
        assert!(h > 5, "text has height: {h}");
    }

    #[test]
    fn terrain_colours_run_from_green_to_pale() {
        assert_eq!(terrain_colour(0.0), RGBColor(70, 140, 80));
        assert_eq!(terrain_colour(1.0), RGBColor(240, 235, 230));
        assert_eq!(terrain_colour(f64::NAN), terrain_colour(0.0));
        assert_ne!(terrain_colour(0.4), terrain_colour(0.6));
    }
}
