//! Curvature along the path (paper Figure 8a): kappa = |P' x P''| / |P'|^3
//! of the B-spline at the plan's sample parameters, against distance flown,
//! with the mean the metrics report.

use super::scene::{distances, Scene};
use super::style::{draw_along_path_mesh, draw_series_legend, padded, series_colour, Ink};
use super::Drawn;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let mut series = Vec::new();
    let (mut hi, mut len) = (0.0f64, 1.0f64);
    for run in &scene.runs {
        let path = &run.plan.path;
        let kappa = run.plan.spline().curvatures(path.len());
        let dist = distances(path);
        let pts: Vec<(f64, f64)> = dist.into_iter().zip(kappa).collect();
        let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len().max(1) as f64;
        for (d, c) in &pts {
            hi = hi.max(*c);
            len = len.max(*d);
        }
        series.push((pts, mean));
    }
    let (_, hi) = padded(0.0, hi, 0.1);
    let mut chart = ChartBuilder::on(area)
        .caption("Curvature along the path", k.font(k.caption))
        .margin((k.tick * 0.8) as i32)
        .x_label_area_size((k.label * 3.2) as u32)
        .y_label_area_size((k.label * 4.4) as u32)
        .build_cartesian_2d(0.0..len, 0.0..hi)?;
    draw_along_path_mesh(&mut chart, k, "curvature κ (1/m)", 3)?;
    let several = scene.runs.len() > 1;
    for (i, (run, (pts, mean))) in scene.runs.iter().zip(&series).enumerate() {
        let colour = series_colour(i);
        let label = if several {
            format!("{} (mean {mean:.4} 1/m)", run.label)
        } else {
            format!("{} curvature", run.label)
        };
        chart
            .draw_series(LineSeries::new(
                pts.iter().copied(),
                colour.stroke_width(k.line),
            ))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        if !several {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, *mean), (len, *mean)],
                    10,
                    6,
                    colour.mix(0.7).stroke_width(2),
                ))?
                .label(format!("mean {mean:.4} 1/m"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.mix(0.7).stroke_width(2))
                });
        }
    }
    draw_series_legend(&mut chart, k)
}
