//! The map seen from above (paper Figure 7b): terrain height as colour with
//! contour lines and a colour bar, obstacle cylinders as circles of their
//! true radius, start, goal, the path and the waypoints.
//!
//! The map keeps equal metres per pixel on both axes, so circles are round
//! and distances can be judged by eye.

use super::scene::{terrain_max, Scene, Waypoint};
use super::style::FLOWN;
use super::style::{
    draw_legend, legend_size, series_colour, terrain_colour, Ink, Key, CYLINDER, FAMILY, GOAL,
    START,
};
use super::Drawn;
use crate::terrain::{Ground, Surface};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let terrain = &scene.terrain;
    let [sx, sy] = terrain.size();
    let hmax = terrain_max(terrain);
    let (w, h) = area.dim_in_pixel();
    let bar_w = (k.tick * 7.5) as u32;
    let (map_area, bar_area) = area.split_horizontally(w.saturating_sub(bar_w));

    // Equal scale: pad the longer side of the plotting area.
    let caption_h = (k.caption * 1.6) as u32;
    let xlab = (k.label * 3.2) as u32;
    let ylab = (k.label * 3.6) as u32;
    let m = (k.tick * 0.8) as u32;
    let avail_w = (w - bar_w).saturating_sub(ylab + 2 * m) as f64;
    let avail_h = h.saturating_sub(caption_h + xlab + 2 * m) as f64;
    let mut px_per_m = (avail_w / sx).min(avail_h / sy);

    // The legend goes beside the map, where it hides nothing, when that
    // costs the map at most a fifth of its size; otherwise into the map's
    // emptiest corner.
    let entries = legend_entries(scene);
    let (lw, lh) = legend_size(area, &entries, k)?;
    let need = (lw + 2 * m as i32) as f64;
    let beside = if avail_w - px_per_m * sx >= need {
        true
    } else {
        let narrower = (avail_w - need) / sx;
        let fits = narrower >= 0.8 * px_per_m;
        if fits {
            px_per_m = narrower;
        }
        fits
    };
    let extra_w = (avail_w - px_per_m * sx).max(0.0) as u32;
    let extra_h = (avail_h - px_per_m * sy).max(0.0) as u32;
    let (ml, mr) = if beside {
        (m, m + extra_w)
    } else {
        (m + extra_w / 2, m + extra_w - extra_w / 2)
    };

    let mut chart = ChartBuilder::on(&map_area)
        .caption(
            match scene.runs.len() {
                0 => "Map: terrain height and obstacles",
                1 => "Map: terrain height, obstacles and path",
                _ => "Map: best path of each algorithm",
            },
            k.font(k.caption),
        )
        .margin_top(m + extra_h / 2)
        .margin_bottom(m + extra_h - extra_h / 2)
        .margin_left(ml)
        .margin_right(mr)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d(0.0..sx, 0.0..sy)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x east (m)")
        .y_desc("y north (m)")
        .axis_desc_style(k.font(k.label))
        .label_style(k.font(k.tick))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;

    // Height colours.
    let plot_px = (px_per_m * sx.max(sy)) as usize;
    let n = if k.raster {
        (plot_px / 3).clamp(40, 200)
    } else {
        60
    };
    let (cw, ch) = (sx / n as f64, sy / n as f64);
    // Real ground is hillshaded; the paper's smooth peaks read well as
    // they are (and its pictures stay as they were).
    let shaded = matches!(terrain, Ground::Dem(_));
    let cell = |k: usize| {
        let (i, j) = (k / n, k % n);
        [i as f64 * cw, j as f64 * ch]
    };
    let colours = super::par_map(n * n, |k| {
        let [x0, y0] = cell(k);
        let (x, y) = (x0 + cw / 2.0, y0 + ch / 2.0);
        let base = terrain_colour(terrain.height(x, y) / hmax);
        if shaded {
            hillshade(base, terrain, [x, y], [cw, ch], [sx, sy])
        } else {
            base
        }
    });
    chart.draw_series(colours.iter().enumerate().map(|(k, colour)| {
        let [x0, y0] = cell(k);
        Rectangle::new([(x0, y0), (x0 + cw, y0 + ch)], colour.filled())
    }))?;
    // About eight contour levels at a round interval (10 m on the paper's map).
    let interval = nice_ceil(hmax / 8.0);
    let segments = contours(terrain, n.min(120), interval, hmax);
    chart.draw_series(
        segments
            .into_iter()
            .map(|s| PathElement::new(vec![s.0, s.1], BLACK.mix(0.3).stroke_width(1))),
    )?;

    // Cylinders, each with its top height.
    let cyl = CYLINDER.stroke_width(2);
    let note = (FAMILY, k.tick * 0.85).into_font().color(&CYLINDER);
    for c in terrain.cylinders() {
        let ring: Vec<(f64, f64)> = (0..=64)
            .map(|s| {
                let a = s as f64 / 64.0 * std::f64::consts::TAU;
                (c.x + c.radius * a.cos(), c.y + c.radius * a.sin())
            })
            .collect();
        chart.draw_series(std::iter::once(PathElement::new(ring, cyl)))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at((c.x, c.y))
                + Cross::new((0, 0), 4, CYLINDER.stroke_width(1))
                + Text::new(format!("{:.0} m", c.height), (5, 3), note.clone()),
        ))?;
    }

    // Data obstacles at their true footprint: no-fly zones in red, the
    // others with their top.
    for o in terrain.shapes() {
        if let crate::terrain::obstacles::Footprint::Polygon(v) = &o.footprint {
            let mut ring: Vec<(f64, f64)> = v.iter().map(|p| (p[0], p[1])).collect();
            ring.push(ring[0]);
            let (colour, label) = match o.top {
                crate::terrain::obstacles::Top::NoFly => (RED, format!("{} (no-fly)", o.name)),
                crate::terrain::obstacles::Top::At(t) => (CYLINDER, format!("{} {t:.0} m", o.name)),
            };
            chart.draw_series(std::iter::once(Polygon::new(
                ring.clone(),
                colour.mix(0.25),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                ring,
                colour.stroke_width(2),
            )))?;
            let font = (FAMILY, k.tick * 0.85).into_font().color(&colour);
            chart.draw_series(std::iter::once(Text::new(label, (v[0][0], v[0][1]), font)))?;
        }
    }
    // Latitude and longitude of the map's corners, over a DEM.
    if let crate::terrain::Ground::Dem(d) = terrain {
        let font = (FAMILY, k.tick * 0.8).into_font().color(&BLACK);
        for (x, y, dy) in [(0.0, 0.0, -14), (sx, sy, 4)] {
            let g = d.ground.geodetic_exact([x, y, d.ground.home_map()[2]]);
            let text = format!("{:.4}\u{b0}, {:.4}\u{b0}", g.lat_deg, g.lon_deg);
            let anchor = if x > 0.0 {
                -(text.len() as i32) * (k.tick * 0.45) as i32
            } else {
                4
            };
            chart.draw_series(std::iter::once(
                EmptyElement::at((x, y)) + Text::new(text, (anchor, dy), font.clone()),
            ))?;
        }
    }

    // Paths and waypoints.
    for (i, run) in scene.runs.iter().enumerate() {
        let colour = series_colour(i);
        chart.draw_series(std::iter::once(PathElement::new(
            run.plan
                .path
                .iter()
                .map(|p| (p[0], p[1]))
                .collect::<Vec<_>>(),
            colour.stroke_width(k.line),
        )))?;
        if !run.waypoints.is_empty() {
            chart.draw_series(DashedLineSeries::new(
                run.waypoints.iter().map(|w| (w.local[0], w.local[1])),
                8,
                5,
                BLACK.stroke_width(2),
            ))?;
            let r = (k.marker as f64 * 0.7) as i32;
            let font = (FAMILY, k.tick * 0.9).into_font();
            chart.draw_series(
                map_marks(&run.waypoints, sx.max(sy) * 0.01)
                    .into_iter()
                    .map(|(x, y, label)| {
                        EmptyElement::at((x, y))
                            + Circle::new((0, 0), r, WHITE.filled())
                            + Circle::new((0, 0), r, BLACK.stroke_width(2))
                            + Text::new(label, (r + 2, -2 * r), font.clone())
                    }),
            )?;
        }
    }

    if scene.flown.len() > 1 {
        chart.draw_series(std::iter::once(PathElement::new(
            scene.flown.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
            FLOWN.stroke_width(k.line.max(2)),
        )))?;
    }

    let mk = k.marker;
    chart.draw_series(std::iter::once(TriangleMarker::new(
        (scene.start[0], scene.start[1]),
        mk + 2,
        START.filled(),
    )))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at((scene.goal[0], scene.goal[1]))
            + Rectangle::new([(-mk, -mk), (mk, mk)], GOAL.filled()),
    ))?;

    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let base = map_area.get_base_pixel();
    let (x0, x1, y0, y1) = (
        xr.start - base.0,
        xr.end - base.0,
        yr.start - base.1,
        yr.end - base.1,
    );
    let at = if beside {
        (x1 + m as i32, y0)
    } else {
        let pad = 8;
        let (right, upper) = quiet_corner(scene);
        (
            if right { x1 - lw - pad } else { x0 + pad },
            if upper { y0 + pad } else { y1 - lh - pad },
        )
    };
    draw_legend(&map_area, at, &entries, k)?;

    colour_bar(
        &bar_area,
        hmax,
        k,
        caption_h + m + extra_h / 2,
        xlab + m + extra_h / 2,
    )
}

/// Waypoint marks on the map: items stacked on one spot (a land below the
/// last waypoint, say) share one mark labelled "13, 14".
fn map_marks(waypoints: &[Waypoint], tol: f64) -> Vec<(f64, f64, String)> {
    let mut marks: Vec<(f64, f64, String)> = Vec::new();
    for w in waypoints {
        let (x, y) = (w.local[0], w.local[1]);
        match marks.last_mut() {
            Some(m) if (m.0 - x).hypot(m.1 - y) < tol => {
                m.2.push_str(&format!(", {}", w.index));
            }
            _ => marks.push((x, y, w.index.to_string())),
        }
    }
    marks
}

/// Legend lines: paths first, then what is common to every view.
fn legend_entries(scene: &Scene) -> Vec<(Key, String)> {
    let several = scene.runs.len() > 1;
    let mut e: Vec<(Key, String)> = scene
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let text = if several {
                r.label.clone()
            } else {
                format!("{} path", r.label)
            };
            (Key::Line(series_colour(i)), text)
        })
        .collect();
    if scene.runs.iter().any(|r| !r.waypoints.is_empty()) {
        e.push((Key::Waypoint, "waypoints and legs".into()));
    }
    if scene.flown.len() > 1 {
        e.push((Key::Line(FLOWN), "flown track".into()));
    }
    e.push((Key::Start, "start".into()));
    e.push((Key::Goal, "goal".into()));
    e.push((Key::Ring, "obstacle cylinder".into()));
    e
}

/// The map corner with the least drawn on it, for the legend: path
/// samples, markers and waypoints count most, cylinder centres a little.
/// Returns (right, upper).
fn quiet_corner(scene: &Scene) -> (bool, bool) {
    let [sx, sy] = scene.terrain.size();
    let mut weighted: Vec<((f64, f64), f64)> = Vec::new();
    for r in &scene.runs {
        weighted.extend(r.plan.path.iter().map(|p| ((p[0], p[1]), 3.0)));
        weighted.extend(r.waypoints.iter().map(|w| ((w.local[0], w.local[1]), 10.0)));
    }
    weighted.push(((scene.start[0], scene.start[1]), 30.0));
    weighted.push(((scene.goal[0], scene.goal[1]), 30.0));
    weighted.extend(scene.terrain.cylinders().iter().map(|c| ((c.x, c.y), 5.0)));
    let corners = [(false, true), (true, true), (false, false), (true, false)];
    let (bw, bh) = (0.45 * sx, 0.3 * sy);
    let cost = |right: bool, upper: bool| -> f64 {
        weighted
            .iter()
            .filter(|((x, y), _)| {
                let in_x = if right { *x > sx - bw } else { *x < bw };
                let in_y = if upper { *y > sy - bh } else { *y < bh };
                in_x && in_y
            })
            .map(|(_, w)| w)
            .sum()
    };
    corners
        .into_iter()
        .map(|(right, upper)| (cost(right, upper), (right, upper)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, corner)| corner)
        .unwrap_or((false, true))
}

/// The height scale beside the map, aligned with its plotting area.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    hmax: f64,
    k: &Ink,
    top: u32,
    bottom: u32,
) -> Drawn {
    let mut bar = ChartBuilder::on(area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_right((k.tick * 0.5) as u32)
        .right_y_label_area_size((k.tick * 5.5) as u32)
        .build_cartesian_2d(0.0..1.0, 0.0..hmax)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("terrain height (m)")
        .axis_desc_style(k.font(k.label))
        .label_style(k.font(k.tick))
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
    let steps = 100;
    bar.draw_series((0..steps).map(|s| {
        let z0 = hmax * s as f64 / steps as f64;
        let z1 = hmax * (s + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, z0), (1.0, z1)],
            terrain_colour((z0 + z1) / 2.0 / hmax).filled(),
        )
    }))?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, 0.0), (1.0, hmax)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// The least of 1, 2, 5 x 10^k that is >= v (v > 0).
fn nice_ceil(v: f64) -> f64 {
    if !(v > 0.0 && v.is_finite()) {
        return 1.0;
    }
    let base = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|c| *c >= v * (1.0 - 1e-9))
        .unwrap_or(10.0 * base)
}

/// `c` lit by a sun in the north-west, 45 degrees up, on the slope at
/// `p` (central differences over one cell, kept inside the map).
fn hillshade(c: RGBColor, t: &Ground, p: [f64; 2], cell: [f64; 2], size: [f64; 2]) -> RGBColor {
    let h = |x: f64, y: f64| t.height(x.clamp(0.0, size[0]), y.clamp(0.0, size[1]));
    let gx = (h(p[0] + cell[0] / 2.0, p[1]) - h(p[0] - cell[0] / 2.0, p[1])) / cell[0];
    let gy = (h(p[0], p[1] + cell[1] / 2.0) - h(p[0], p[1] - cell[1] / 2.0)) / cell[1];
    let n = (gx * gx + gy * gy + 1.0).sqrt();
    // Light from (-1, 1, sqrt 2) / 2: west, north, up.
    let lambert = ((gx - gy) / 2.0 + std::f64::consts::FRAC_1_SQRT_2) / n;
    let f = if lambert.is_finite() {
        (0.45 + 0.55 * lambert / std::f64::consts::FRAC_1_SQRT_2).clamp(0.3, 1.2)
    } else {
        1.0
    };
    let s = |v: u8| (f64::from(v) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(s(c.0), s(c.1), s(c.2))
}

/// Contour segments of the terrain at every multiple of `interval` up to
/// `hmax`, by marching squares over an n x n grid.
fn contours(terrain: &Ground, n: usize, interval: f64, hmax: f64) -> Vec<((f64, f64), (f64, f64))> {
    let [sx, sy] = terrain.size();
    let (dx, dy) = (sx / n as f64, sy / n as f64);
    let heights = super::par_map((n + 1) * (n + 1), |k| {
        let (i, j) = (k / (n + 1), k % (n + 1));
        terrain.height(i as f64 * dx, j as f64 * dy)
    });
    let h: Vec<&[f64]> = heights.chunks(n + 1).collect();
    let mut out = Vec::new();
    let mut level = interval;
    while level < hmax {
        for i in 0..n {
            for j in 0..n {
                // Corners counter-clockwise from (i, j).
                let c = [
                    (i as f64 * dx, j as f64 * dy, h[i][j]),
                    ((i + 1) as f64 * dx, j as f64 * dy, h[i + 1][j]),
                    ((i + 1) as f64 * dx, (j + 1) as f64 * dy, h[i + 1][j + 1]),
                    (i as f64 * dx, (j + 1) as f64 * dy, h[i][j + 1]),
                ];
                let mut cross = Vec::with_capacity(4);
                for e in 0..4 {
                    let (a, b) = (c[e], c[(e + 1) % 4]);
                    if (a.2 < level) != (b.2 < level) {
                        let t = (level - a.2) / (b.2 - a.2);
                        cross.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                    }
                }
                // Two crossings: one segment; four (a saddle): pair them in order.
                for pair in cross.chunks_exact(2) {
                    out.push((pair[0], pair[1]));
                }
            }
        }
        level += interval;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{Peak, PeakKind};

    #[test]
    fn contour_intervals_are_round() {
        assert_eq!(nice_ceil(47.0 / 8.0), 10.0);
        assert_eq!(nice_ceil(235.0 / 8.0), 50.0);
        assert_eq!(nice_ceil(2.0), 2.0);
        assert_eq!(nice_ceil(0.3), 0.5);
    }

    #[test]
    fn contour_of_one_peak_circles_its_centre() {
        let t = Ground::Peaks(crate::terrain::Terrain::from_peaks(
            [100.0, 100.0],
            vec![Peak {
                kind: PeakKind::Peak,
                x: 50.0,
                y: 50.0,
                height: 40.0,
                sigma_x: 10.0,
                sigma_y: 10.0,
            }],
        ));
        // h = 40 exp(-r^2/100) = 20  =>  r = 10 sqrt(ln 2).
        let segs = contours(&t, 100, 20.0, 40.0);
        assert!(segs.len() > 20);
        let want = 10.0 * 2f64.ln().sqrt();
        for (a, _) in segs {
            let r = ((a.0 - 50.0).powi(2) + (a.1 - 50.0).powi(2)).sqrt();
            assert!((r - want).abs() < 0.3, "r = {r}, want {want}");
        }
    }
}
