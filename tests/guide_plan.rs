//! The corridor search in `dhole plan`: a path that must first fly away
//! from the goal (out of a no-fly cup), one that must find the gap in a
//! ridge under a low ceiling and one that snakes through a maze are
//! planned, and every leg of the mission written keeps the fence margin
//! (checked here with plain geometry, not with dhole's own check); where no
//! corridor exists the plan is refused with exit 1, naming what closes the
//! way, and nothing is written.

use std::path::{Path, PathBuf};
use std::process::Output;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("missions/scenarios/{name}.toml"))
}

fn plan(mission: &Path, out: &Path, budget: &str) -> Output {
    crate::common::dhole()
        .arg("plan")
        .arg(mission)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--no-render", "--budget", budget])
        .output()
        .expect("dhole runs")
}

/// The map positions of the mission's waypoints from plan.json, in order.
fn track(out: &Path) -> Vec<[f64; 2]> {
    let text = std::fs::read_to_string(out.join("plan.json")).expect("plan.json written");
    let v: serde_json::Value = serde_json::from_str(&text).expect("plan.json parses");
    v["waypoints"]
        .as_array()
        .expect("waypoints")
        .iter()
        .filter_map(|w| {
            let l = w["local"].as_array()?;
            Some([l[0].as_f64()?, l[1].as_f64()?])
        })
        .collect()
}

fn dist_point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let l2 = abx * abx + aby * aby;
    let t = if l2 == 0.0 {
        0.0
    } else {
        (((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / l2).clamp(0.0, 1.0)
    };
    (p[0] - a[0] - t * abx).hypot(p[1] - a[1] - t * aby)
}

fn crosses(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let o = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    o(a, b, c) * o(a, b, d) < 0.0 && o(c, d, a) * o(c, d, b) < 0.0
}

fn inside(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut c = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        {
            c = !c;
        }
    }
    c
}

/// Least distance of the leg a-b from the polygon (0 when it enters).
fn leg_clearance(a: [f64; 2], b: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    if inside(a, poly) || inside(b, poly) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..poly.len() {
        let (c, e) = (poly[i], poly[(i + 1) % poly.len()]);
        if crosses(a, b, c, e) {
            return 0.0;
        }
        d = d
            .min(dist_point_segment(a, c, e))
            .min(dist_point_segment(b, c, e))
            .min(dist_point_segment(c, a, b))
            .min(dist_point_segment(e, a, b));
    }
    d
}

const CUP: [[f64; 2]; 8] = [
    [15.0, 45.0],
    [85.0, 45.0],
    [85.0, 15.0],
    [78.0, 15.0],
    [78.0, 40.0],
    [22.0, 40.0],
    [22.0, 15.0],
    [15.0, 15.0],
];

#[test]
fn out_of_a_cup_away_from_the_goal_keeping_the_margin() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cup");
    let o = plan(&scenario("cup"), &out, "4000");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let t = track(&out);
    // The way out is south, away from the goal at y = 90, below the cup.
    assert!(t.iter().any(|p| p[1] < 15.0), "{t:?}");
    assert!(t.last().unwrap()[1] > 89.0);
    let worst = t
        .windows(2)
        .map(|w| leg_clearance(w[0], w[1], &CUP))
        .fold(f64::INFINITY, f64::min);
    assert!(worst >= 2.0 - 1e-6, "a leg comes {worst:.3} m from the cup");
}

#[test]
fn through_the_gap_in_a_ridge_under_a_low_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gap");
    let o = plan(&scenario("ridge-gap"), &out, "4000");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Crossing the ridge line y = 60 only where the gap is (x > 72).
    let t = track(&out);
    for w in t.windows(2) {
        if (w[0][1] - 60.0) * (w[1][1] - 60.0) <= 0.0 {
            let f = (60.0 - w[0][1]) / (w[1][1] - w[0][1]);
            let x = w[0][0] + f * (w[1][0] - w[0][0]);
            assert!(x > 72.0, "crosses the ridge at x = {x:.1}: {t:?}");
        }
    }
}

/// The maze's four walls, as in missions/scenarios/maze.toml.
const MAZE: [[[f64; 2]; 4]; 4] = [
    [[18.0, 0.0], [23.0, 0.0], [23.0, 72.0], [18.0, 72.0]],
    [[38.0, 28.0], [43.0, 28.0], [43.0, 100.0], [38.0, 100.0]],
    [[58.0, 0.0], [63.0, 0.0], [63.0, 72.0], [58.0, 72.0]],
    [[78.0, 28.0], [83.0, 28.0], [83.0, 100.0], [78.0, 100.0]],
];

#[test]
fn a_winding_corridor_gets_the_control_points_to_follow_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("maze");
    // The maze file leaves control_points at its default of 10; its
    // corridor turns through about 680 degrees.
    let o = plan(&scenario("maze"), &out, "20000");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(out.join("plan.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let n = v["control_points"].as_array().unwrap().len();
    assert!(n >= 25, "{n} control points for eight turns");
    let t = track(&out);
    for wall in &MAZE {
        let worst = t
            .windows(2)
            .map(|w| leg_clearance(w[0], w[1], wall))
            .fold(f64::INFINITY, f64::min);
        assert!(worst >= 2.0 - 1e-6, "a leg comes {worst:.3} m from a wall");
    }
}

#[test]
fn no_corridor_is_refused_naming_what_closes_it() {
    let dir = tempfile::tempdir().unwrap();
    // The ridge with its gap filled: the ceiling closes the way.
    let text = std::fs::read_to_string(scenario("ridge-gap")).unwrap();
    let mut closed = text.clone();
    for x in [80.0, 95.0] {
        closed.push_str(&format!(
            "\n[[terrain.peaks]]\nkind = \"peak\"\nx = {x}\ny = 60.0\nheight = 50.0\nsigma_x = 8.0\nsigma_y = 8.0\n"
        ));
    }
    let m = dir.path().join("ridge-closed.toml");
    std::fs::write(&m, closed).unwrap();
    let out = dir.path().join("ridge");
    let o = plan(&m, &out, "200");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no corridor") && err.contains("map.z_max"),
        "{err}"
    );
    assert!(!out.join("plan.json").exists() && !out.join("mission.plan").exists());

    // The cup closed at its foot but for a 2 m slit, narrower than twice
    // the margin: the zone closes the way.
    let foot = "[[15.0, 45.0], [85.0, 45.0], [85.0, 2.0], [51.0, 2.0], [51.0, 5.0], [78.0, 5.0], \
                [78.0, 40.0], [22.0, 40.0], [22.0, 5.0], [49.0, 5.0], [49.0, 2.0], [15.0, 2.0]]";
    let text = std::fs::read_to_string(scenario("cup")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("polygon = "))
        .expect("the cup's polygon");
    let cup = text.replace(line, &format!("polygon = {foot}"));
    let m = dir.path().join("cup-closed.toml");
    std::fs::write(&m, &cup).unwrap();
    let out = dir.path().join("cup");
    let o = plan(&m, &out, "200");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no-fly zone `cup`"), "{err}");
    assert!(!out.join("plan.json").exists());
}
