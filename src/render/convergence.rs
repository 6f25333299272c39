//! Convergence (paper Figures 6 and 9): best fitness so far against fitness
//! evaluations. A compare folder gives the mean over runs with the
//! mean +- one standard deviation and the min..max range shaded; a single
//! plan gives its own trace.
//!
//! Early bests can be orders of magnitude above the final one (the loop
//! penalty), so a wide range switches the fitness axis to log10.

use super::scene::{ConvergenceCurve, Scene};
use super::style::{draw_series_legend, padded, series_colour, Ink};
use super::Drawn;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub(crate) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let curves = &scene.curves;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut emax: f64 = 1.0;
    for c in curves {
        let (l, h) = match &c.range {
            Some((l, h)) => (l.as_slice(), h.as_slice()),
            None => (c.best.as_slice(), c.best.as_slice()),
        };
        for v in l.iter().chain(h).chain(&c.best) {
            if v.is_finite() {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        for e in &c.evals {
            emax = emax.max(*e);
        }
    }
    if !lo.is_finite() {
        // A plan.json without a trace still gets its other panels drawn.
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "Convergence: no fitness trace recorded",
            (w as i32 / 2, h as i32 / 2),
            k.font(k.caption).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        return Ok(());
    }
    let log = lo > 0.0 && hi / lo > 20.0;
    let f = |v: f64| {
        if log {
            v.max(f64::MIN_POSITIVE).log10()
        } else {
            v
        }
    };
    let (ylo, yhi) = padded(f(lo), f(hi), 0.05);

    let caption = if curves.iter().any(|c| c.range.is_some()) {
        "Convergence: mean best fitness over runs"
    } else {
        "Convergence: best fitness so far"
    };
    // Decimals by magnitude so tick labels stay short.
    let digits = |span: f64| {
        if span >= 100.0 {
            0
        } else if span >= 1.0 {
            1
        } else {
            3
        }
    };
    let dec = digits(hi - lo);
    let y_fmt = move |v: &f64| {
        let v = if log { 10f64.powf(*v) } else { *v };
        let d = if log { digits(v) } else { dec };
        format!("{v:.d$}")
    };
    let widest = y_fmt(&yhi).len().max(y_fmt(&ylo).len()) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, k.font(k.caption))
        .margin((k.tick * 0.8) as i32)
        .x_label_area_size((k.label * 3.2) as u32)
        .y_label_area_size((k.tick * 0.62 * widest + k.label * 2.0) as u32)
        .build_cartesian_2d(0.0..emax, ylo..yhi)?;
    chart
        .configure_mesh()
        .x_desc("fitness evaluations")
        .y_desc(if log {
            "best fitness F (log scale)"
        } else {
            "best fitness F"
        })
        .axis_desc_style(k.font(k.label))
        .label_style(k.font(k.tick))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&y_fmt)
        // On the log axis, one label per decade lands on powers of ten.
        .y_labels(if log {
            ((yhi - ylo).ceil() as usize + 1).max(2)
        } else {
            10
        })
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;

    let mut shaded = false;
    // Many overlapping bands need lighter ink to stay readable.
    let (light, dark) = if curves.len() > 2 {
        (0.07, 0.16)
    } else {
        (0.12, 0.25)
    };
    for (i, c) in curves.iter().enumerate() {
        let colour = series_colour(i);
        if let Some((l, h)) = &c.range {
            chart.draw_series(std::iter::once(band(c, l, h, &f, colour.mix(light))))?;
            shaded = true;
        }
        if let Some(sd) = &c.std {
            // mean - std can fall below the best run (skewed spreads) or
            // below zero; no run was there, so the band stops at the least.
            let floor = |k: usize| match &c.range {
                Some((l, _)) => l.get(k).copied().unwrap_or(f64::MIN),
                None => f64::MIN,
            };
            let l: Vec<f64> = c
                .best
                .iter()
                .zip(sd)
                .enumerate()
                .map(|(k, (m, s))| (m - s).max(floor(k)))
                .collect();
            let h: Vec<f64> = c.best.iter().zip(sd).map(|(m, s)| m + s).collect();
            chart.draw_series(std::iter::once(band(c, &l, &h, &f, colour.mix(dark))))?;
        }
        let last = c.best.last().copied().unwrap_or(f64::NAN);
        chart
            .draw_series(LineSeries::new(
                c.evals.iter().zip(&c.best).map(|(e, b)| (*e, f(*b))),
                colour.stroke_width(k.line),
            ))?
            .label(format!("{} (final {last:.3})", c.label))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
    }
    if shaded {
        // Explain the shading once, in neutral grey.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("shaded: mean ± std (dark), min..max (light)")
            .legend(|(x, y)| {
                EmptyElement::at((x, y))
                    + Rectangle::new([(0, -7), (20, 7)], BLACK.mix(0.12).filled())
                    + Rectangle::new([(0, -3), (20, 3)], BLACK.mix(0.3).filled())
            });
    }
    draw_series_legend(&mut chart, k)
}

/// The area between two curves over a curve's evaluations.
fn band(
    c: &ConvergenceCurve,
    lo: &[f64],
    hi: &[f64],
    f: &impl Fn(f64) -> f64,
    style: RGBAColor,
) -> Polygon<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = c.evals.iter().zip(hi).map(|(e, v)| (*e, f(*v))).collect();
    pts.extend(c.evals.iter().zip(lo).rev().map(|(e, v)| (*e, f(*v))));
    Polygon::new(pts, style.filled())
}
