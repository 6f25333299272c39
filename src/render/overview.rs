//! The default picture: one sheet with the 3D view, the map, the profile and
//! the convergence, under a title that says which plan this is and how
//! good it is (algorithm, seeds, fitness, length, clearance, verdicts).

use super::scene::{Scene, Source};
use super::style::Ink;
use super::{convergence, profile, terrain3d, top, Drawn};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub(crate) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    k: &Ink,
) -> Drawn {
    let (_, h) = root.dim_in_pixel();
    let title_h = ((k.caption * 3.4) as u32).min(h / 5);
    let (head, body) = root.split_vertically(title_h);
    let (line1, line2) = title(scene);
    let big = k.font(k.caption * 1.3);
    let small = k.font(k.label);
    let (w, _) = head.dim_in_pixel();
    let centre = |s: TextStyle<'static>| s.pos(Pos::new(HPos::Center, VPos::Center));
    head.draw(&Text::new(
        line1,
        (w as i32 / 2, (title_h as f64 * 0.34) as i32),
        centre(big),
    ))?;
    head.draw(&Text::new(
        line2,
        (w as i32 / 2, (title_h as f64 * 0.74) as i32),
        centre(small),
    ))?;

    if scene.runs.is_empty() {
        // Two panels of the same shape as in the 2 x 2 sheet, under the title.
        let (bw, bh) = body.dim_in_pixel();
        let (row, _) = body.split_vertically((bh / 2).max(bw * 7 / 20).min(bh));
        let panels = row.split_evenly((1, 2));
        terrain3d::draw(&panels[0], scene, k)?;
        top::draw(&panels[1], scene, k)?;
        return Ok(());
    }
    let panels = body.split_evenly((2, 2));
    terrain3d::draw(&panels[0], scene, k)?;
    top::draw(&panels[1], scene, k)?;
    profile::draw(&panels[2], scene, k)?;
    convergence::draw(&panels[3], scene, k)?;
    Ok(())
}

/// Two title lines: what this is, then the numbers that judge it.
pub(crate) fn title(scene: &Scene) -> (String, String) {
    match scene.source {
        Source::Mission => (
            format!("{}: terrain (no path planned yet)", scene.mission),
            format!(
                "terrain seed {} · start ({:.0}, {:.0}, {:.0}) m · goal ({:.0}, {:.0}, {:.0}) m · {} obstacles",
                scene.terrain_seed,
                scene.start[0],
                scene.start[1],
                scene.start[2],
                scene.goal[0],
                scene.goal[1],
                scene.goal[2],
                scene.terrain.cylinders().len()
            ),
        ),
        Source::Plan => {
            let p = &scene.runs[0].plan;
            let m = &p.metrics;
            (
                format!(
                    "{} on {}: fitness {:.4}, path length {:.1} m",
                    scene.runs[0].label, p.mission, p.fitness.total, m.path_length_m
                ),
                format!(
                    "seed {} · terrain seed {} · min clearance {:.1} m (h_safe {:.0} m) · {} · {} · {} evaluations",
                    p.seed,
                    p.terrain_seed,
                    m.min_clearance_m,
                    p.settings.h_safe,
                    if m.collision_free { "collision free" } else { "COLLISION" },
                    if m.margin_ok { "margin ok" } else { "MARGIN VIOLATED" },
                    p.evaluations
                ),
            )
        }
        Source::Compare => {
            let names: Vec<&str> = scene.runs.iter().map(|r| r.label.as_str()).collect();
            let best: Vec<String> = scene
                .runs
                .iter()
                .map(|r| format!("{} {:.3}", r.label, r.plan.fitness.total))
                .collect();
            let mut second = format!("best fitness: {}", best.join(", "));
            if let Some(note) = &scene.terrain_note {
                second.push_str(&format!(" · {note}"));
            } else {
                second.push_str(&format!(" · terrain seed {}", scene.terrain_seed));
            }
            (
                format!("{}: {} compared (best run of each)", scene.mission, names.join(" vs ")),
                second,
            )
        }
    }
}
