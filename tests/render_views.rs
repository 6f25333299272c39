//! `dhole render` on the paper scenario: every view to PNG and SVG, at the
//! requested size, with content, labels and legends; markers where
//! plan.json puts them; `dhole plan` writing overview.png.

use crate::common::render as render_common;

use render_common::{dhole, paper_mission, paper_plan, read_png, run_ok};
use serde_json::Value;
use std::ffi::OsStr;
use std::path::Path;

const VIEWS: [&str; 7] = [
    "overview",
    "3d",
    "top",
    "side",
    "profile",
    "curvature",
    "convergence",
];

fn render(input: &Path, out: &Path, view: &str, size: Option<(u32, u32)>) {
    let (w, h) = size.map_or((String::new(), String::new()), |(w, h)| {
        (w.to_string(), h.to_string())
    });
    let mut args: Vec<&OsStr> = vec![
        "render".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--view".as_ref(),
        view.as_ref(),
    ];
    if size.is_some() {
        let more: [&OsStr; 4] = [
            "--width".as_ref(),
            w.as_ref(),
            "--height".as_ref(),
            h.as_ref(),
        ];
        args.extend(more);
    }
    run_ok(&args);
}

fn plan_json(file: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(file).unwrap()).unwrap()
}

#[test]
fn every_view_renders_png_at_the_requested_size_and_is_not_blank() {
    let plan = paper_plan("idoa");
    let dir = tempfile::tempdir().unwrap();
    for view in VIEWS {
        let out = dir.path().join(format!("{view}.png"));
        render(&plan, &out, view, Some((900, 700)));
        let pic = read_png(&out);
        assert_eq!((pic.width, pic.height), (900, 700), "{view}");
        let colours = pic.distinct_colours();
        assert!(colours > 50, "{view}: only {colours} colours");
    }
}

#[test]
fn default_sizes_are_1600x1200_for_the_overview_and_1200x900_otherwise() {
    let plan = paper_plan("idoa");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.png");
    render(&plan, &out, "overview", None);
    let pic = read_png(&out);
    assert_eq!((pic.width, pic.height), (1600, 1200));
    assert!(pic.distinct_colours() > 200);
    let out = dir.path().join("p.png");
    render(&plan, &out, "profile", None);
    let pic = read_png(&out);
    assert_eq!((pic.width, pic.height), (1200, 900));
}

#[test]
fn every_view_renders_svg_with_axis_labels_and_legend_entries() {
    let plan = paper_plan("idoa");
    let p = plan_json(&plan);
    // The profile marks the least clearance at the path's own samples
    // (its unit tests check the value); the overview's title carries the
    // whole-curve figure of plan.json.
    let clearance = "min clearance ".to_string();
    let title_clearance = format!(
        "min clearance {:.1} m",
        p["metrics"]["min_clearance_m"].as_f64().unwrap()
    );
    let fitness = format!("fitness {:.4}", p["fitness"]["total"].as_f64().unwrap());
    let profile = [
        "distance along path (m)",
        "altitude (m)",
        "h_safe band (10 m above terrain)",
        "terrain under path",
        "IDOA path altitude",
        clearance.as_str(),
    ];
    let expect: Vec<(&str, Vec<&str>)> = vec![
        (
            "3d",
            vec![
                "x east (m)",
                "y north (m)",
                "z (m)",
                "IDOA path",
                "start",
                "goal",
                "obstacle cylinder",
            ],
        ),
        (
            "top",
            vec![
                "x east (m)",
                "y north (m)",
                "terrain height (m)",
                "IDOA path",
                "start",
                "goal",
                "obstacle cylinder",
                " m\n</text>",
            ],
        ),
        ("profile", profile.to_vec()),
        ("side", profile.to_vec()),
        (
            "curvature",
            vec![
                "distance along path (m)",
                "curvature κ (1/m)",
                "IDOA curvature",
                "mean ",
            ],
        ),
        (
            "convergence",
            vec!["fitness evaluations", "best fitness F", "IDOA (final "],
        ),
        (
            "overview",
            vec![
                "IDOA on paper",
                fitness.as_str(),
                title_clearance.as_str(),
                "path length",
                "x east (m)",
                "terrain height (m)",
                "altitude (m)",
                "fitness evaluations",
            ],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (view, words) in expect {
        let out = dir.path().join(format!("{view}.svg"));
        render(&plan, &out, view, None);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.starts_with("<svg"), "{view}: not an SVG");
        assert!(svg.contains("font-family=\"sans-serif\""), "{view}");
        for w in words {
            assert!(svg.contains(w), "{view}: SVG lacks `{w}`");
        }
    }
}

/// Start (green triangle) and goal (magenta square) on the map sit where
/// plan.json says: the map has equal scale, so the pixel offset between
/// them has the direction and relative size of the metric one.
#[test]
fn top_view_puts_start_and_goal_where_plan_json_says() {
    let plan = paper_plan("idoa");
    let p = plan_json(&plan);
    let xy = |k: &str| (p[k][0].as_f64().unwrap(), p[k][1].as_f64().unwrap());
    let (s, g) = (xy("start"), xy("goal"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("top.png");
    render(&plan, &out, "top", Some((1200, 900)));
    let pic = read_png(&out);
    let ps = pic.blob_centre([0, 170, 0]).expect("start marker drawn");
    let pg = pic.blob_centre([220, 0, 220]).expect("goal marker drawn");
    // Screen y grows downwards, north upwards.
    let (dx, dy) = (pg.0 - ps.0, ps.1 - pg.1);
    let (mx, my) = (g.0 - s.0, g.1 - s.1);
    let scale = dx / mx;
    assert!(scale > 3.0, "map scale {scale} px/m");
    assert!(
        (dy / my - scale).abs() < 0.05 * scale,
        "equal scale: {} vs {scale}",
        dy / my
    );
    // The map's plotting area spans most of the picture: the start sits
    // 10% in from the left and bottom of a 100 m map.
    assert!(
        ps.0 < 1200.0 * 0.35 && ps.1 > 900.0 * 0.6,
        "start at {ps:?}"
    );
}

/// `dhole plan` records the mission items in plan.json; the 3D view and
/// the map number each item that has a map position, and only those.
#[test]
fn waypoints_are_drawn_when_plan_json_has_them() {
    let plan = paper_plan("idoa");
    let mut p = plan_json(&plan);
    let items = p["waypoints"]
        .as_array()
        .expect("plan records waypoints")
        .clone();
    assert!(items.len() >= 3);
    let last = items.len() - 1;
    let kept = items[last - 1]["index"].as_u64().unwrap();
    let dropped = items[last]["index"].as_u64().unwrap();
    // An item without a position (an RTL, say) gets no mark.
    p["waypoints"][last]["local"] = Value::Null;
    let dir = tempfile::tempdir().unwrap();
    let with = dir.path().join("plan.json");
    std::fs::write(&with, serde_json::to_vec(&p).unwrap()).unwrap();
    for view in ["3d", "top"] {
        let out = dir.path().join(format!("{view}.svg"));
        render(&with, &out, view, None);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.contains("waypoints and legs"), "{view}");
        assert!(
            svg.contains(&format!(">\n{kept}\n</text>")),
            "{view}: item {kept} numbered"
        );
        assert!(
            !svg.contains(&format!(">\n{dropped}\n</text>")),
            "{view}: item {dropped} has no position"
        );
    }
    let out = dir.path().join("profile.svg");
    render(&with, &out, "profile", None);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("mission legs and waypoints"));
}

#[test]
fn a_mission_file_renders_its_terrain_and_refuses_path_views() {
    let dir = tempfile::tempdir().unwrap();
    let mission = paper_mission();
    for view in ["overview", "3d", "top"] {
        let out = dir.path().join(format!("{view}.png"));
        render(&mission, &out, view, Some((800, 600)));
        assert!(read_png(&out).distinct_colours() > 50, "{view}");
    }
    let out = dir.path().join("o.svg");
    render(&mission, &out, "overview", None);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("paper: terrain (no path planned yet)"));
    assert!(svg.contains("terrain height (m)"));
    let bad = dir.path().join("profile.png");
    let o = dhole(&[
        "render".as_ref(),
        mission.as_os_str(),
        "-o".as_ref(),
        bad.as_os_str(),
        "--view".as_ref(),
        "profile".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("paper.toml") && err.contains("profile"),
        "{err}"
    );
    assert!(!bad.exists(), "no file on failure");
}

#[test]
fn bad_inputs_exit_2_and_name_the_file() {
    let plan = paper_plan("idoa");
    let dir = tempfile::tempdir().unwrap();
    let jpg = dir.path().join("x.jpg");
    let o = dhole(&[
        "render".as_ref(),
        plan.as_os_str(),
        "-o".as_ref(),
        jpg.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("x.jpg"));

    let missing = dir.path().join("nope.json");
    let png = dir.path().join("x.png");
    let o = dhole(&[
        "render".as_ref(),
        missing.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.json"));

    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "{\"format\": 1}").unwrap();
    let o = dhole(&[
        "render".as_ref(),
        broken.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("broken.json") && err.contains("mission"),
        "{err}"
    );

    let o = dhole(&[
        "render".as_ref(),
        plan.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
        "--width".as_ref(),
        "10".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!png.exists());
}

#[test]
fn plan_writes_overview_png_unless_no_render() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mission = paper_mission();
    run_ok(&[
        "plan".as_ref(),
        mission.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let pic = read_png(&out.join("overview.png"));
    assert_eq!((pic.width, pic.height), (1600, 1200));
    assert!(pic.distinct_colours() > 200);

    let bare = dir.path().join("bare");
    run_ok(&[
        "plan".as_ref(),
        mission.as_os_str(),
        "--out".as_ref(),
        bare.as_os_str(),
        "--quiet".as_ref(),
        "--no-render".as_ref(),
    ]);
    assert!(bare.join("plan.json").exists());
    assert!(!bare.join("overview.png").exists());
}
