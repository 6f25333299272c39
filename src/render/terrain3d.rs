//! The oblique 3D view (paper Figures 2 and 7a): the terrain as a shaded
//! surface, obstacle cylinders as wire frames, start, goal, the B-spline
//! path and the mission waypoints with the straight legs between them.
//!
//! plotters draws in call order and has no depth buffer, so the surface
//! quads are sorted far to near (painter's algorithm) before drawing. The
//! cylinders, path and markers come after the surface: a path hidden behind
//! a hill is still shown, which is what a reader checking it wants.

use super::scene::{terrain_max, Scene, Waypoint};
use super::style::{
    draw_series_legend, series_colour, terrain_colour, Ink, CYLINDER, FAMILY, GOAL, START,
};
use super::Drawn;
use crate::terrain::Surface;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Plotters' 3D y axis is vertical: a world point [x east, y north, z up]
/// goes to (y, z, x). The cyclic order keeps the frame right-handed, so
/// the picture is not a mirror image of the map.
fn p3(p: [f64; 3]) -> (f64, f64, f64) {
    (p[1], p[2], p[0])
}

pub(crate) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let terrain = &scene.terrain;
    let [sx, sy] = terrain.size();
    let hmax = terrain_max(terrain);
    let mut top = hmax.max(scene.start[2]).max(scene.goal[2]);
    for r in &scene.runs {
        for p in &r.plan.path {
            top = top.max(p[2]);
        }
        for w in &r.waypoints {
            top = top.max(w.local[2]);
        }
    }
    for c in terrain.cylinders() {
        top = top.max(c.height);
    }
    let top = (top * 1.08).ceil();

    let mut chart = ChartBuilder::on(area)
        .caption(
            if scene.runs.is_empty() {
                "Terrain and obstacles (3D)"
            } else {
                "Terrain, obstacles and path (3D)"
            },
            k.font(k.caption),
        )
        .margin((k.tick * 0.8) as i32)
        .build_cartesian_3d(0.0..sy, 0.0..top, 0.0..sx)?;
    // True horizontal proportions; the vertical is exaggerated a little less
    // than plotters' cube would, so hills look like hills.
    let (w, h) = area.dim_in_pixel();
    let d = (w.min(h) as f64 * 0.8) as i32;
    let (dz, dx) = if sx >= sy {
        (d, (d as f64 * sy / sx) as i32)
    } else {
        ((d as f64 * sx / sy) as i32, d)
    };
    let dy = (d as f64 * (top / sx.max(sy)).clamp(0.3, 0.65)) as i32;
    chart.set_3d_pixel_range((dx, dy, dz));
    chart.with_projection(|mut pb| {
        // Seen from the south-east, a little above: the map's origin on the
        // left, east towards the viewer, north to the right; a path from
        // the south-west to the north-east crosses the picture left to right.
        pb.yaw = -0.7;
        pb.pitch = 0.42;
        pb.scale = 0.92;
        pb.into_matrix()
    });

    let fmt = |v: &f64| format!("{v:.0}");
    // Map y (plotters x) shares its 0 corner with map x's far end;
    // one number there is enough.
    let fmt_north = |v: &f64| {
        if v.abs() < 1e-9 {
            String::new()
        } else {
            format!("{v:.0}")
        }
    };
    chart
        .configure_axes()
        .label_style(k.font(k.tick))
        .x_labels(6)
        .y_labels(((dy as f64 / (k.tick * 2.4)) as usize).clamp(2, 6))
        .z_labels(6)
        .max_light_lines(1)
        .x_formatter(&fmt_north)
        .y_formatter(&fmt)
        .z_formatter(&fmt)
        .draw()?;

    // Shaded surface, far quads first.
    let n = if k.raster { 64 } else { 36 };
    let step = (sx / n as f64, sy / n as f64);
    // Light from the south-west, above: relief reads well from the
    // south-east viewpoint.
    let light = normalise([-0.6, -0.4, 1.0]);
    let mut quads = Vec::with_capacity(n * n);
    {
        let coord = chart.as_coord_spec();
        // The terrain under each quad: its corners, its centre and the
        // slope there.
        let cells = super::par_map(n * n, |k| {
            let (i, j) = (k / n, k % n);
            let (x0, y0) = (i as f64 * step.0, j as f64 * step.1);
            let (x1, y1) = (x0 + step.0, y0 + step.1);
            let corners =
                [[x0, y0], [x1, y0], [x1, y1], [x0, y1]].map(|[x, y]| [x, y, terrain.height(x, y)]);
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            let ch = terrain.height(cx, cy);
            let gx = (terrain.height(x1, cy) - terrain.height(x0, cy)) / step.0;
            let gy = (terrain.height(cx, y1) - terrain.height(cx, y0)) / step.1;
            (corners, [cx, cy, ch], [gx, gy])
        });
        for (corners, [cx, cy, ch], [gx, gy]) in cells {
            let nrm = normalise([-gx, -gy, 1.0]);
            let lambert = (nrm[0] * light[0] + nrm[1] * light[1] + nrm[2] * light[2]).max(0.0);
            let base = terrain_colour(ch / hmax);
            let f = 0.55 + 0.45 * lambert;
            let shade = RGBColor(
                (base.0 as f64 * f) as u8,
                (base.1 as f64 * f) as u8,
                (base.2 as f64 * f) as u8,
            );
            let (a, b, c) = p3([cx, cy, ch]);
            let depth = coord.projected_depth(&a, &b, &c);
            quads.push((depth, corners, shade));
        }
    }
    quads.sort_by_key(|q| std::cmp::Reverse(q.0));
    let edge = BLACK.mix(0.08);
    {
        let plot = chart.plotting_area();
        for (_, c, shade) in &quads {
            let ring: Vec<_> = c.iter().map(|p| p3(*p)).collect();
            plot.draw(&Polygon::new(ring.clone(), shade.filled()))?;
            if k.raster {
                // A faint mesh, drawn with its quad so hidden edges stay
                // hidden, shows the slope where the shading is flat.
                let mut ring = ring;
                ring.push(p3(c[0]));
                plot.draw(&PathElement::new(ring, edge))?;
            }
        }
    }

    // Obstacle cylinders: top and bottom rings and four posts.
    let cyl = CYLINDER.mix(0.7).stroke_width(1);
    let mut first = true;
    for c in terrain.cylinders() {
        let ring = |z: f64| -> Vec<(f64, f64, f64)> {
            (0..=48)
                .map(|s| {
                    let a = s as f64 / 48.0 * std::f64::consts::TAU;
                    p3([c.x + c.radius * a.cos(), c.y + c.radius * a.sin(), z])
                })
                .collect()
        };
        let s = chart.draw_series(std::iter::once(PathElement::new(ring(c.height), cyl)))?;
        if first {
            s.label("obstacle cylinder")
                .legend(move |(x, y)| Circle::new((x + 10, y), 7, CYLINDER.stroke_width(2)));
            first = false;
        }
        chart.draw_series(std::iter::once(PathElement::new(ring(0.0), cyl)))?;
        chart.draw_series((0..4).map(|q| {
            let a = q as f64 * std::f64::consts::FRAC_PI_2 + 0.4;
            let (x, y) = (c.x + c.radius * a.cos(), c.y + c.radius * a.sin());
            PathElement::new(vec![p3([x, y, 0.0]), p3([x, y, c.height])], cyl)
        }))?;
    }

    // Data obstacles at their footprint: a prism from the ground at each
    // corner to the top (a no-fly zone to the top of the picture, in red).
    for o in terrain.shapes() {
        if let crate::terrain::obstacles::Footprint::Polygon(v) = &o.footprint {
            let (colour, z_top) = match o.top {
                crate::terrain::obstacles::Top::NoFly => (RED, top),
                crate::terrain::obstacles::Top::At(t) => (CYLINDER, t),
            };
            let style = colour.mix(0.8).stroke_width(1);
            let mut ring: Vec<[f64; 2]> = v.clone();
            ring.push(v[0]);
            let at = |z: &dyn Fn(f64, f64) -> f64| -> Vec<(f64, f64, f64)> {
                ring.iter()
                    .map(|p| p3([p[0], p[1], z(p[0], p[1])]))
                    .collect()
            };
            chart.draw_series(std::iter::once(PathElement::new(at(&|_, _| z_top), style)))?;
            chart.draw_series(std::iter::once(PathElement::new(
                at(&|x, y| terrain.height(x, y)),
                style,
            )))?;
            chart.draw_series(v.iter().map(|p| {
                PathElement::new(
                    vec![
                        p3([p[0], p[1], terrain.height(p[0], p[1])]),
                        p3([p[0], p[1], z_top]),
                    ],
                    style,
                )
            }))?;
        }
    }

    // Paths, each with a faint shadow on the ground so its map position
    // reads off the surface.
    let several = scene.runs.len() > 1;
    for (i, run) in scene.runs.iter().enumerate() {
        let colour = series_colour(i);
        let shadow: Vec<_> = run
            .plan
            .path
            .iter()
            .map(|p| p3([p[0], p[1], terrain.height(p[0], p[1])]))
            .collect();
        chart.draw_series(std::iter::once(PathElement::new(
            shadow,
            BLACK.mix(0.35).stroke_width(1),
        )))?;
        let label = if several {
            run.label.clone()
        } else {
            format!("{} path", run.label)
        };
        chart
            .draw_series(std::iter::once(PathElement::new(
                run.plan.path.iter().map(|p| p3(*p)).collect::<Vec<_>>(),
                colour.stroke_width(k.line),
            )))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        draw_waypoints(&mut chart, &run.waypoints, k, i == 0)?;
    }

    let m = k.marker;
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            p3(scene.start),
            m + 2,
            START.filled(),
        )))?
        .label("start")
        .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 7, START.filled()));
    chart
        .draw_series(std::iter::once(
            EmptyElement::at(p3(scene.goal)) + Rectangle::new([(-m, -m), (m, m)], GOAL.filled()),
        ))?
        .label("goal")
        .legend(move |(x, y)| Rectangle::new([(x + 4, y - 6), (x + 16, y + 6)], GOAL.filled()));

    // Axis names: plotters' 3D axes have ticks but no titles.
    let name = k.font(k.label);
    chart.draw_series([
        Text::new("x east (m)", p3([sx * 0.45, -sy * 0.3, 0.0]), name.clone()),
        Text::new("y north (m)", p3([sx * 1.3, sy * 0.45, 0.0]), name.clone()),
        Text::new("z (m)", p3([-sx * 0.02, -sy * 0.04, top * 1.08]), name),
    ])?;

    draw_series_legend(&mut chart, k)
}

/// Waypoints as numbered white dots joined by the straight legs the
/// autopilot will fly.
fn draw_waypoints<'a, DB: DrawingBackend + 'a, X, Y, Z>(
    chart: &mut ChartContext<'a, DB, plotters::coord::cartesian::Cartesian3d<X, Y, Z>>,
    waypoints: &[Waypoint],
    k: &Ink,
    legend: bool,
) -> Drawn
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Z: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    if waypoints.is_empty() {
        return Ok(());
    }
    let legs = chart.draw_series(std::iter::once(PathElement::new(
        waypoints.iter().map(|w| p3(w.local)).collect::<Vec<_>>(),
        BLACK.stroke_width(2),
    )))?;
    if legend {
        legs.label("waypoints and legs").legend(|(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (20, 0)], BLACK.stroke_width(2))
                + Circle::new((10, 0), 5, WHITE.filled())
                + Circle::new((10, 0), 5, BLACK.stroke_width(2))
        });
    }
    let r = (k.marker as f64 * 0.7) as i32;
    let font = (FAMILY, k.tick * 0.9).into_font();
    chart.draw_series(waypoints.iter().map(|w| {
        EmptyElement::at(p3(w.local))
            + Circle::new((0, 0), r, WHITE.filled())
            + Circle::new((0, 0), r, BLACK.stroke_width(2))
            + Text::new(w.index.to_string(), (r + 2, -2 * r), font.clone())
    }))?;
    Ok(())
}

fn normalise(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}
