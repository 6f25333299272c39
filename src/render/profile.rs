//! The vertical profile (paper Figure 8b): altitude along the path against
//! distance flown, with the terrain under the path, the h_safe band above
//! it, the obstacle cylinders the path crosses and the minimum clearance
//! marked where it occurs.
//!
//! With several paths (a compare folder) each flies over different ground,
//! so the shared picture is clearance above the terrain instead.

use super::scene::{distances, min_clearance, Run, Scene};
use super::style::{
    draw_along_path_mesh, draw_legend, draw_series_legend, legend_size, padded, series_colour, Ink,
    Key, FAMILY, FLOWN,
};
use super::Drawn;
use crate::terrain::{Ground, Surface};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const GROUND: RGBColor = RGBColor(150, 110, 70);
const BAND: RGBColor = RGBColor(255, 170, 40);
const MARK: RGBColor = RGBColor(210, 0, 0);
const GAP: RGBColor = RGBColor(130, 0, 130);

pub(crate) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    if scene.runs.len() > 1 {
        return draw_clearances(area, scene, k);
    }
    let Some(run) = scene.runs.first() else {
        return Ok(());
    };
    draw_one(area, scene, run, k)
}

/// Dense points of the B-spline between the plan's samples, with the
/// ground and cylinder tops under them: the samples are equally spaced in
/// the spline parameter, so on a long straight stretch they can be far
/// apart, and the picture must not hide what lies between them.
struct Track {
    /// Dense points per sample interval.
    sub: usize,
    /// Distance along the path, metres.
    d: Vec<f64>,
    /// Path east, metres.
    x: Vec<f64>,
    /// Path north, metres.
    y: Vec<f64>,
    /// Path altitude, metres.
    z: Vec<f64>,
    /// Terrain height, metres.
    ground: Vec<f64>,
    /// Top of the highest cylinder whose footprint holds the point.
    cylinder: Vec<Option<f64>>,
}

/// Spacing of the dense points, metres: fine against the narrowest hill.
const DENSE_STEP_M: f64 = 0.5;

fn track(terrain: &Ground, run: &Run) -> Track {
    let m = run.plan.path.len();
    // Points per sample interval, so that the longest interval is cut into
    // DENSE_STEP_M pieces; sample i is then dense point i * sub.
    let widest = distances(&run.plan.path)
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(0.0, f64::max);
    let sub = ((widest / DENSE_STEP_M).ceil() as usize).clamp(4, 400);
    let pts: Vec<[f64; 3]> = run
        .plan
        .spline()
        .sample(sub * (m - 1) + 1)
        .into_iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let d = distances(&pts);
    let ground = super::par_map(pts.len(), |k| terrain.height(pts[k][0], pts[k][1]));
    let cylinder = pts
        .iter()
        .map(|&[x, y, _]| {
            terrain
                .cylinders()
                .iter()
                .filter(|c| (x - c.x).powi(2) + (y - c.y).powi(2) < c.radius * c.radius)
                .map(|c| c.height)
                .reduce(f64::max)
        })
        .collect();
    Track {
        sub,
        d,
        x: pts.iter().map(|p| p[0]).collect(),
        y: pts.iter().map(|p| p[1]).collect(),
        z: pts.iter().map(|p| p[2]).collect(),
        ground,
        cylinder,
    }
}

/// The dense points of a track in runs of [`Nearest::RUN`], each with its
/// bounding box in the plane: what finds the point nearest a waypoint
/// without measuring the distance to every point.
struct Nearest {
    /// [x0, x1, y0, y1] of each run.
    boxes: Vec<[f64; 4]>,
}

impl Nearest {
    const RUN: usize = 64;

    fn new(tr: &Track) -> Nearest {
        let boxes =
            tr.x.chunks(Self::RUN)
                .zip(tr.y.chunks(Self::RUN))
                .map(|(xs, ys)| {
                    let (x0, x1) = xs
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                            (a.min(v), b.max(v))
                        });
                    let (y0, y1) = ys
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                            (a.min(v), b.max(v))
                        });
                    [x0, x1, y0, y1]
                })
                .collect();
        Nearest { boxes }
    }

    /// The index of the dense point nearest (x, y) in the plane, the
    /// first of equally near ones: the same as measuring every point.
    /// `guess` (a point likely near, such as the previous waypoint's)
    /// only makes it faster. A run is skipped when even the nearest
    /// corner of its box is farther than the best point so far; rounding
    /// is monotone, so no point in it can be nearer or as near.
    fn index(&self, tr: &Track, x: f64, y: f64, guess: usize) -> usize {
        let dist = |k: usize| (tr.x[k] - x).powi(2) + (tr.y[k] - y).powi(2);
        if tr.x.is_empty() {
            return 0;
        }
        let mut best = guess.min(tr.x.len() - 1);
        let mut best_d = dist(best);
        for (r, b) in self.boxes.iter().enumerate() {
            let ex = (b[0] - x).max(x - b[1]).max(0.0);
            let ey = (b[2] - y).max(y - b[3]).max(0.0);
            if ex.powi(2) + ey.powi(2) > best_d {
                continue;
            }
            let start = r * Self::RUN;
            for k in start..(start + Self::RUN).min(tr.x.len()) {
                let d = dist(k);
                if d < best_d || (d == best_d && k < best) {
                    best = k;
                    best_d = d;
                }
            }
        }
        best
    }
}

fn draw_one<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    run: &Run,
    k: &Ink,
) -> Drawn {
    let path = &run.plan.path;
    let tr = track(&scene.terrain, run);
    // Distance of sample i.
    let dist: Vec<f64> = (0..path.len()).map(|i| tr.d[i * tr.sub]).collect();
    let total = tr.d.last().copied().unwrap_or(1.0).max(1e-6);
    let h_safe = scene.h_safe;
    let mut top: f64 = tr.z.iter().copied().fold(0.0, f64::max);
    for (g, c) in tr.ground.iter().zip(&tr.cylinder) {
        top = top.max(g + h_safe);
        if let Some(c) = c {
            top = top.max(c + h_safe);
        }
    }
    for w in &run.waypoints {
        top = top.max(w.local[2]);
    }
    let mut top = top * 1.12;

    // Everything the legend lists, worked out before the chart so the
    // legend can have its own column beside the plot and hide nothing.
    let crosses_cylinder = tr.cylinder.iter().any(Option::is_some);
    // The mission the autopilot flies: each waypoint at the distance of the
    // nearest point of the curve (waypoints lie on it, or above it where
    // margin repair lifted them).
    let near = Nearest::new(&tr);
    let mut guess = 0;
    let legs: Vec<(f64, f64)> = run
        .waypoints
        .iter()
        .map(|w| {
            let [x, y, _] = w.local;
            guess = near.index(&tr, x, y, guess);
            (tr.d[guess], w.local[2])
        })
        .collect();
    // Samples below the margin, judged as plan.json's `margin_ok` is.
    let low: Vec<(f64, f64)> = (1..path.len().saturating_sub(1))
        .filter(|&i| below_margin(&scene.terrain, path[i], h_safe))
        .map(|i| (dist[i], path[i][2]))
        .collect();
    let sampled = min_clearance(&scene.terrain, path);
    // The least clearance on the curve from sample 1 to sample m-2 (the
    // stretch next to start and goal is at the altitudes the mission file
    // chose), shown when the samples miss it.
    let sampled_c = sampled.map_or(f64::INFINITY, |m| m.1);
    let dense = (tr.sub..tr.d.len().saturating_sub(tr.sub))
        .map(|j| (j, tr.z[j] - tr.ground[j]))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|d| d.1 < sampled_c - 0.5);

    let colour = series_colour(0);
    let mut entries: Vec<(Key, String)> = Vec::new();
    if crosses_cylinder {
        entries.push((
            Key::Fill(BLACK.mix(0.18)),
            "obstacle cylinder under path".into(),
        ));
        entries.push((Key::Dashed(BLACK.mix(0.6)), "cylinder top + h_safe".into()));
    }
    entries.push((
        Key::Fill(BAND.mix(0.35)),
        format!("h_safe band ({h_safe:.0} m above terrain)"),
    ));
    entries.push((Key::Fill(GROUND.mix(0.85)), "terrain under path".into()));
    entries.push((Key::Line(colour), format!("{} path altitude", run.label)));
    if !legs.is_empty() {
        entries.push((Key::Waypoint, "mission legs and waypoints".into()));
    }
    let flown = flown_along(&tr, &scene.flown);
    if !flown.is_empty() {
        top = top.max(flown.iter().map(|p| p.1 * 1.12).fold(0.0, f64::max));
        entries.push((
            Key::Line(FLOWN),
            "flown altitude (at the nearest point of the path)".into(),
        ));
    }
    if !low.is_empty() {
        entries.push((
            Key::Dot(MARK),
            format!("below margin ({} samples)", low.len()),
        ));
    }
    if let Some((_, c)) = sampled {
        entries.push((
            Key::Bar(MARK),
            format!("min clearance {c:.1} m (at samples)"),
        ));
    }
    if let Some((_, c)) = dense {
        entries.push((
            Key::Bar(GAP),
            format!("min clearance between samples {c:.1} m"),
        ));
    }
    let (lw, _) = legend_size(area, &entries, k)?;
    let m = (k.tick * 0.8) as i32;
    let (w, _) = area.dim_in_pixel();
    // Beside the plot when that leaves the plot most of the width.
    let beside = (lw + 2 * m) as f64 <= w as f64 * 0.4;

    let mut chart = ChartBuilder::on(area)
        .caption("Altitude profile along the path", k.font(k.caption))
        .margin(m)
        .margin_right(if beside { lw + 2 * m } else { m })
        .x_label_area_size((k.label * 3.2) as u32)
        .y_label_area_size((k.label * 3.6) as u32)
        .build_cartesian_2d(0.0..total, 0.0..top)?;
    draw_along_path_mesh(&mut chart, k, "altitude (m)", 0)?;

    // Cylinders the path crosses, as the solid the margin rule measures
    // from, with their top + h_safe.
    let mut i = 0;
    while i < tr.d.len() {
        if tr.cylinder[i].is_none() {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < tr.d.len() && tr.cylinder[j + 1].is_some() {
            j += 1;
        }
        let mut poly: Vec<(f64, f64)> = vec![(tr.d[i], 0.0)];
        poly.extend((i..=j).map(|q| (tr.d[q], tr.cylinder[q].unwrap_or(0.0))));
        poly.push((tr.d[j], 0.0));
        chart.draw_series(std::iter::once(Polygon::new(
            poly,
            BLACK.mix(0.18).filled(),
        )))?;
        chart.draw_series(DashedLineSeries::new(
            (i..=j).map(|q| (tr.d[q], tr.cylinder[q].unwrap_or(0.0) + h_safe)),
            6,
            4,
            BLACK.mix(0.6).stroke_width(2),
        ))?;
        i = j + 1;
    }

    // h_safe band above the terrain, then the terrain.
    let mut band: Vec<(f64, f64)> =
        tr.d.iter()
            .zip(&tr.ground)
            .map(|(d, g)| (*d, g + h_safe))
            .collect();
    band.extend(tr.d.iter().zip(&tr.ground).rev().map(|(d, g)| (*d, *g)));
    chart.draw_series(std::iter::once(Polygon::new(band, BAND.mix(0.35).filled())))?;
    chart.draw_series(AreaSeries::new(
        tr.d.iter().copied().zip(tr.ground.iter().copied()),
        0.0,
        GROUND.mix(0.85),
    ))?;

    chart.draw_series(LineSeries::new(
        tr.d.iter().copied().zip(tr.z.iter().copied()),
        colour.stroke_width(k.line),
    ))?;

    if !legs.is_empty() {
        chart.draw_series(LineSeries::new(legs.iter().copied(), BLACK.stroke_width(2)))?;
        let r = (k.marker as f64 * 0.55) as i32;
        chart.draw_series(legs.iter().map(|p| {
            EmptyElement::at(*p)
                + Circle::new((0, 0), r, WHITE.filled())
                + Circle::new((0, 0), r, BLACK.stroke_width(2))
        }))?;
    }

    if !flown.is_empty() {
        chart.draw_series(LineSeries::new(
            flown.iter().copied(),
            FLOWN.stroke_width(k.line.max(2)),
        ))?;
    }

    let r = (k.line + 2) as i32;
    chart.draw_series(low.iter().map(|p| Circle::new(*p, r, MARK.filled())))?;

    if let Some((i, c)) = sampled {
        let d = dist[i];
        let z = path[i][2];
        let ground = z - c;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(d, ground), (d, z)],
            MARK.stroke_width(k.line.max(2)),
        )))?;
        let font = (FAMILY, k.legend).into_font().color(&MARK);
        // Keep the note inside the plot whichever end the minimum is near.
        let (dx, anchor) = if d > total * 0.7 {
            (-12, HPos::Right)
        } else {
            (12, HPos::Left)
        };
        chart.draw_series(std::iter::once(
            EmptyElement::at((d, (ground + z) / 2.0))
                + Circle::new((0, 0), 3, MARK.filled())
                + Text::new(
                    format!("{c:.1} m"),
                    (dx, 0),
                    font.pos(Pos::new(anchor, VPos::Center)),
                ),
        ))?;
    }
    if let Some((j, _)) = dense {
        chart.draw_series(DashedLineSeries::new(
            [(tr.d[j], tr.ground[j]), (tr.d[j], tr.z[j])],
            5,
            3,
            GAP.stroke_width(k.line.max(2)),
        ))?;
    }

    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    let at = if beside {
        (xr.end - base.0 + m, yr.start - base.1)
    } else {
        let (lw, _) = legend_size(area, &entries, k)?;
        match legend_side(&tr, &legs, h_safe, total) {
            SeriesLabelPosition::UpperRight => (xr.end - base.0 - lw - 8, yr.start - base.1 + 8),
            _ => (xr.start - base.0 + 8, yr.start - base.1 + 8),
        }
    };
    draw_legend(area, at, &entries, k)
}

/// The flown track's points as (distance along the planned path of the
/// dense point nearest each horizontally, flown altitude): a track that
/// follows its legs draws over the planned profile.
fn flown_along(tr: &Track, flown: &[[f64; 3]]) -> Vec<(f64, f64)> {
    flown
        .iter()
        .map(|p| {
            let j = (0..tr.d.len())
                .min_by(|&a, &b| {
                    let da = (tr.x[a] - p[0]).powi(2) + (tr.y[a] - p[1]).powi(2);
                    let db = (tr.x[b] - p[0]).powi(2) + (tr.y[b] - p[1]).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap_or(0);
            (tr.d[j], p[2])
        })
        .collect()
}

/// The upper corner over the lower end of the picture: the legend is tall
/// and should cover sky, not the path.
fn legend_side(
    tr: &Track,
    waypoints: &[(f64, f64)],
    h_safe: f64,
    total: f64,
) -> SeriesLabelPosition {
    let high = |from: f64, to: f64| {
        let mut m: f64 = 0.0;
        for (j, d) in tr.d.iter().enumerate() {
            if (from..=to).contains(d) {
                m = m.max(tr.z[j]).max(tr.ground[j] + h_safe);
                if let Some(c) = tr.cylinder[j] {
                    m = m.max(c + h_safe);
                }
            }
        }
        m
    };
    let mut left = high(0.0, total * 0.45);
    let mut right = high(total * 0.55, total);
    for &(d, z) in waypoints {
        if d < total * 0.5 {
            left = left.max(z);
        } else {
            right = right.max(z);
        }
    }
    if left <= right {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    }
}

/// True when a path point is less than h_safe above the terrain, or inside
/// a cylinder's footprint less than h_safe above its top.
fn below_margin(terrain: &Ground, [x, y, z]: [f64; 3], h_safe: f64) -> bool {
    if z - terrain.height(x, y) < h_safe {
        return true;
    }
    terrain.cylinders().iter().any(|c| {
        (x - c.x).powi(2) + (y - c.y).powi(2) < c.radius * c.radius && z < c.height + h_safe
    })
}

/// Clearance above the terrain along each path, with h_safe.
fn draw_clearances<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let mut series = Vec::new();
    let (mut lo, mut hi, mut len) = (0.0f64, scene.h_safe, 1.0f64);
    for run in &scene.runs {
        let path = &run.plan.path;
        let dist = distances(path);
        let terrain = run_ground(scene, run);
        let clear: Vec<(f64, f64)> = dist
            .iter()
            .zip(path)
            .map(|(d, p)| (*d, p[2] - terrain.height(p[0], p[1])))
            .collect();
        for (d, c) in &clear {
            lo = lo.min(*c);
            hi = hi.max(*c);
            len = len.max(*d);
        }
        series.push(clear);
    }
    let (lo, hi) = padded(lo, hi, 0.08);
    let mut chart = ChartBuilder::on(area)
        .caption("Clearance above terrain along each path", k.font(k.caption))
        .margin((k.tick * 0.8) as i32)
        .x_label_area_size((k.label * 3.2) as u32)
        .y_label_area_size((k.label * 3.6) as u32)
        .build_cartesian_2d(0.0..len, lo.min(0.0)..hi)?;
    draw_along_path_mesh(&mut chart, k, "height above terrain (m)", 0)?;
    let h = scene.h_safe;
    chart
        .draw_series(std::iter::once(Polygon::new(
            vec![(0.0, 0.0), (len, 0.0), (len, h), (0.0, h)],
            BAND.mix(0.3).filled(),
        )))?
        .label(format!("below h_safe ({h:.0} m)"))
        .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], BAND.mix(0.3).filled()));
    for (i, (run, clear)) in scene.runs.iter().zip(&series).enumerate() {
        let colour = series_colour(i);
        let min = min_clearance(&run_ground(scene, run), &run.plan.path);
        let label = match min {
            Some((_, c)) => format!("{} (min {c:.1} m)", run.label),
            None => run.label.clone(),
        };
        chart
            .draw_series(LineSeries::new(
                clear.iter().copied(),
                colour.stroke_width(k.line),
            ))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        if let Some((j, c)) = min {
            chart.draw_series(std::iter::once(Circle::new(
                (clear[j].0, c),
                k.marker / 2 + 2,
                colour.filled(),
            )))?;
        }
    }
    draw_series_legend(&mut chart, k)
}

/// The ground a run flew over: its own Eq. 1 terrain, or the scene's DEM
/// (a DEM plan's record names the file the scene read).
fn run_ground(scene: &Scene, run: &Run) -> Ground {
    if run.plan.terrain.dem.is_some() {
        scene.terrain.clone()
    } else {
        run.plan
            .ground()
            .unwrap_or_else(|_| Ground::flat(run.plan.terrain.size))
    }
}

#[cfg(test)]
mod tests {
    use super::{Nearest, Track};
    use crate::render::scene::tests::plan_over_a_peak;
    use crate::render::{render, Format, Scene, View};
    use std::path::Path;

    #[test]
    fn the_nearest_point_is_the_first_of_the_nearest_by_every_point() {
        // A track that doubles back on itself, with repeated points.
        let n = 1000;
        let x: Vec<f64> = (0..n)
            .map(|k| (k as f64 * 0.05).sin() * 300.0 + (k / 7) as f64)
            .collect();
        let y: Vec<f64> = (0..n).map(|k| (k as f64 * 0.031).cos() * 200.0).collect();
        let tr = Track {
            sub: 1,
            d: (0..n).map(|k| k as f64).collect(),
            z: vec![0.0; n],
            ground: vec![0.0; n],
            cylinder: vec![None; n],
            x,
            y,
        };
        let near = Nearest::new(&tr);
        let mut guess = 0;
        for q in 0..300 {
            let (px, py) = (
                (q as f64 * 7.3) % 700.0 - 350.0,
                (q as f64 * 3.1) % 500.0 - 250.0,
            );
            let every = (0..n)
                .min_by(|&a, &b| {
                    let da = (tr.x[a] - px).powi(2) + (tr.y[a] - py).powi(2);
                    let db = (tr.x[b] - px).powi(2) + (tr.y[b] - py).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap();
            guess = near.index(&tr, px, py, (guess * 31 + 17) % n);
            assert_eq!(guess, every, "query {q}");
            // A point of the track itself.
            let k = (q * 13) % n;
            assert_eq!(near.index(&tr, tr.x[k], tr.y[k], q % n), k);
        }
    }

    #[test]
    fn clearance_missed_between_samples_is_marked() {
        let scene = Scene::of_plan(Path::new("t.json"), plan_over_a_peak());
        let svg = render(&scene, View::Profile, Format::Svg, (800, 600)).unwrap();
        let svg = String::from_utf8(svg).unwrap();
        assert!(
            svg.contains("min clearance 20.0 m (at samples)"),
            "sampled minimum"
        );
        assert!(
            svg.contains("min clearance between samples 5.0 m"),
            "the curve's own minimum over the summit"
        );
        assert!(svg.contains("cylinder top + h_safe"));
        assert!(
            !svg.contains("below margin"),
            "no sample is below the margin"
        );
    }
}
