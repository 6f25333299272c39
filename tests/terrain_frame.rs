//! Terrain-frame missions judged and planned as ArduPilot flies them:
//! each leg at the vehicle's terrain (whole-metre heights on its grid of
//! TERRAIN_SPACING metres, interpolated, shifted by the reference offset
//! that puts the terrain at home on home's altitude) plus the height
//! above terrain interpolated between the leg's ends. The spacing is the
//! mission file's `vehicle.terrain_spacing` (100 by default), a parameter
//! file's TERRAIN_SPACING, or the vehicle's own at upload.
//!
//! The flown legs are recomputed here from the GeoTIFF and the grid
//! arithmetic of `sitl_terrain::reference` (checked against ArduCopter
//! SITL), independently of dhole's own model and verdict.

use crate::common::{run_in, text};
use crate::sitl_terrain::reference;

use dhole::plan::PlanRecord;
use dhole::terrain::dem::Dem;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// missions/jacksboro.toml with its files named by absolute path (and
/// `alt_ref = "terrain"` when `terrain`), written into `dir`.
fn jacksboro(dir: &Path, terrain: bool) -> PathBuf {
    let missions = root().join("missions");
    let src = std::fs::read_to_string(missions.join("jacksboro.toml")).unwrap();
    let mut out = src
        .replace(
            "dem = \"dem/jacksboro.tif\"",
            &format!(
                "dem = {:?}",
                missions.join("dem/jacksboro.tif").display().to_string()
            ),
        )
        .replace(
            "obstacles = \"jacksboro-obstacles.geojson\"",
            &format!(
                "obstacles = {:?}",
                missions
                    .join("jacksboro-obstacles.geojson")
                    .display()
                    .to_string()
            ),
        );
    if terrain {
        out = out.replace("[vehicle]\n", "[vehicle]\nalt_ref = \"terrain\"\n");
        assert!(out.contains("alt_ref = \"terrain\""), "no [vehicle] table");
    }
    let path = dir.join(if terrain {
        "jacksboro-terrain.toml"
    } else {
        "jacksboro.toml"
    });
    std::fs::write(&path, out).unwrap();
    path
}

/// The rows of a .waypoints file, home (row 0) first.
fn rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split('\t').map(str::to_string).collect())
        .collect()
}

/// The plan's ground AMSL at (lat, lon): the DEM plus the plan's shift.
struct Ground {
    dem: Dem,
    shift: f64,
}

impl Ground {
    fn of(plan_json: &Path) -> Ground {
        let record: PlanRecord =
            serde_json::from_slice(&std::fs::read(plan_json).unwrap()).unwrap();
        let d = record.terrain.dem.clone().expect("planned over a DEM");
        Ground {
            dem: Dem::load(&d.file).unwrap(),
            shift: d.shift_m,
        }
    }

    fn at(&self, lat: f64, lon: f64) -> f64 {
        self.dem.height(lat, lon).unwrap() + self.shift
    }
}

/// One flown leg's least clearance above the DEM: (clearance, lat, lon).
type Lowest = (f64, f64, f64);

/// The least clearance above the DEM of every terrain-frame leg of the
/// mission file `wpl` as ArduPilot flies it, by the item each leg flies
/// to (1-based). Samples every metre; the take-off is the leg's start at
/// home with the take-off's height above terrain.
fn flown_clearances(wpl: &Path, ground: &Ground) -> Vec<(usize, Lowest)> {
    flown_clearances_at(wpl, ground, 100.0)
}

/// [`flown_clearances`] over the vehicle's grid every `spacing` metres.
fn flown_clearances_at(wpl: &Path, ground: &Ground, spacing: f64) -> Vec<(usize, Lowest)> {
    flown_extremes_at(wpl, ground, spacing)
        .into_iter()
        .map(|(i, lowest, _)| (i, lowest))
        .collect()
}

/// [`flown_clearances`] with each leg's greatest height above the DEM as
/// flown beside its least.
fn flown_extremes(wpl: &Path, ground: &Ground) -> Vec<(usize, Lowest, f64)> {
    flown_extremes_at(wpl, ground, 100.0)
}

/// [`flown_extremes`] over the vehicle's grid every `spacing` metres.
fn flown_extremes_at(wpl: &Path, ground: &Ground, spacing: f64) -> Vec<(usize, Lowest, f64)> {
    let rows = rows(wpl);
    let f = |r: &[String], k: usize| r[k].parse::<f64>().unwrap();
    let home = (f(&rows[0], 8), f(&rows[0], 9), f(&rows[0], 10));
    let e7 = |d: f64| (d * 1e7).round() as i64;
    let g = |lat: f64, lon: f64| ground.at(lat, lon);
    let vehicle = |lat: f64, lon: f64| reference::height(e7(lat), e7(lon), spacing, &g);
    let offset = (home.2 - vehicle(home.0, home.1)).clamp(-30.0, 30.0);
    let mut out = Vec::new();
    let mut prev: Option<(f64, f64, f64)> = None;
    for (i, r) in rows.iter().enumerate().skip(1) {
        let command = r[3].as_str();
        let frame = r[2].as_str();
        match command {
            "22" => {
                assert_eq!(frame, "10", "take-off in the terrain frame");
                prev = Some((home.0, home.1, f(r, 10)));
            }
            "16" => {
                assert_eq!(frame, "10", "item {i} in the terrain frame");
                let to = (f(r, 8), f(r, 9), f(r, 10));
                let from = prev.expect("a take-off before the waypoints");
                let (dn, de) = (
                    (to.0 - from.0) * 111_000.0,
                    (to.1 - from.1) * 111_000.0 * from.0.to_radians().cos(),
                );
                let n = (dn.hypot(de).ceil() as usize).max(1);
                let mut lowest: Lowest = (f64::INFINITY, 0.0, 0.0);
                let mut highest = f64::NEG_INFINITY;
                for k in 0..=n {
                    let t = k as f64 / n as f64;
                    let (lat, lon) = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
                    let flown = vehicle(lat, lon) + offset + from.2 + t * (to.2 - from.2);
                    let c = flown - g(lat, lon);
                    if c < lowest.0 {
                        lowest = (c, lat, lon);
                    }
                    highest = highest.max(c);
                }
                out.push((i, lowest, highest));
                prev = Some(to);
            }
            _ => {}
        }
    }
    out
}

/// The .waypoints of a relative-frame plan rewritten in the terrain
/// frame: each positioned item at its height above the DEM as plan.json
/// records it (what `export --alt-ref terrain` wrote before legs were
/// judged as flown).
fn as_terrain_frame(plan_dir: &Path, out: &Path) {
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(plan_dir.join("plan.json")).unwrap()).unwrap();
    let wps = plan["waypoints"].as_array().unwrap();
    let mut rows = rows(&plan_dir.join("mission.waypoints"));
    for (row, wp) in rows[1..].iter_mut().zip(wps) {
        if let Some(agl) = wp["alt_terrain"].as_f64() {
            if row[2] == "3" {
                row[2] = "10".into();
                row[10] = format!("{agl:.6}");
            }
        }
    }
    let body: Vec<String> = rows.iter().map(|r| r.join("\t")).collect();
    std::fs::write(out, format!("QGC WPL 110\n{}\n", body.join("\n"))).unwrap();
}

#[test]
fn check_fails_terrain_frame_legs_that_dip_under_h_safe_as_flown() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let toml = jacksboro(d, false);
    let out = run_in(
        &[
            "plan",
            toml.to_str().unwrap(),
            "--out",
            "rel",
            "--no-render",
        ],
        d,
    );
    assert!(out.status.success(), "{}", text(&out));
    // Its straight legs keep h_safe: the relative file passes.
    let rel = d.join("rel/mission.waypoints");
    let c = run_in(&["check", rel.to_str().unwrap()], d);
    assert!(c.status.success(), "{}", text(&c));
    // The same positions in the terrain frame, each at its height above
    // the DEM: flown over the vehicle's grid, some legs come closer.
    let terrain = d.join("rel/terrain.waypoints");
    as_terrain_frame(&d.join("rel"), &terrain);
    let ground = Ground::of(&d.join("rel/plan.json"));
    let flown = flown_clearances(&terrain, &ground);
    let short: Vec<&(usize, Lowest)> = flown.iter().filter(|(_, l)| l.0 < 29.9).collect();
    assert!(
        !short.is_empty(),
        "no leg dips under h_safe as flown: {flown:?}"
    );
    let c = run_in(&["check", terrain.to_str().unwrap()], d);
    let t = text(&c);
    assert_eq!(c.status.code(), Some(1), "{t}");
    assert!(t.contains("as flown in the terrain frame"), "{t}");
    // Every leg the independent computation finds short by more than a
    // few centimetres is named, with its shortfall and where.
    for (item, (c, _, _)) in short {
        if *c < 29.9 {
            let line = t
                .lines()
                .find(|l| l.starts_with(&format!("item {item}: clearance above terrain")))
                .unwrap_or_else(|| panic!("leg to item {item} ({c:.2} m) not named:\n{t}"));
            assert!(line.contains("short at lat "), "{line}");
        }
    }
    // `export --alt-ref terrain` is held to the same verdict.
    let e = run_in(
        &[
            "export",
            d.join("rel/plan.json").to_str().unwrap(),
            "--alt-ref",
            "terrain",
            "--format",
            "waypoints",
            "-o",
            "t.waypoints",
        ],
        d,
    );
    assert_eq!(e.status.code(), Some(1), "{}", text(&e));
    assert!(
        text(&e).contains("as flown in the terrain frame"),
        "{}",
        text(&e)
    );
    assert!(!d.join("t.waypoints").exists());
}

/// The Jacksboro mission in the terrain frame, with `vehicle` added to
/// its `[vehicle]` table, planned into `d/t`: its .waypoints, and the
/// ground its plan.json was planned over.
fn planned_in_terrain_frame(d: &Path, vehicle: &str) -> (PathBuf, Ground) {
    let toml = jacksboro(d, true);
    let with = std::fs::read_to_string(&toml)
        .unwrap()
        .replace("[vehicle]\n", &format!("[vehicle]\n{vehicle}"));
    std::fs::write(&toml, with).unwrap();
    let out = run_in(
        &["plan", toml.to_str().unwrap(), "--out", "t", "--no-render"],
        d,
    );
    assert!(out.status.success(), "{}", text(&out));
    (
        d.join("t/mission.waypoints"),
        Ground::of(&d.join("t/plan.json")),
    )
}

#[test]
fn plan_in_the_terrain_frame_keeps_h_safe_as_flown() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (wpl, ground) = planned_in_terrain_frame(d, "");
    let flown = flown_clearances(&wpl, &ground);
    assert!(flown.len() > 100, "{}", flown.len());
    let (item, lowest) = flown
        .iter()
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .copied()
        .unwrap();
    eprintln!(
        "least flown clearance {:.3} m on the leg to item {item} at ({:.6}, {:.6})",
        lowest.0, lowest.1, lowest.2
    );
    // h_safe, less what the metre sampling along a straight line of
    // latitude and longitude (rather than the vehicle's own track) can
    // differ by.
    assert!(lowest.0 >= 30.0 - 0.05, "{item}: {lowest:?}");
    // Each waypoint's height above terrain is its AMSL altitude less the
    // DEM there.
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("t/plan.json")).unwrap()).unwrap();
    for wp in plan["waypoints"].as_array().unwrap() {
        if wp["command"] != 16 {
            continue;
        }
        let (lat, lon) = (wp["lat"].as_f64().unwrap(), wp["lon"].as_f64().unwrap());
        let agl = wp["alt_terrain"].as_f64().unwrap();
        let amsl = wp["alt_amsl"].as_f64().unwrap();
        assert!(
            (amsl - ground.at(lat, lon) - agl).abs() < 1.0,
            "item {}: {agl} vs {amsl}",
            wp["index"]
        );
    }
    // The mission as written passes its own check.
    let c = run_in(&["check", wpl.to_str().unwrap()], d);
    assert!(c.status.success(), "{}", text(&c));
}

#[test]
fn vehicle_terrain_is_the_reference_grid_over_the_dem() {
    use dhole::apterrain::vehicle::VehicleTerrain;
    use dhole::apterrain::Placement;
    let dem = Dem::load(&root().join("missions/dem/jacksboro.tif")).unwrap();
    let source = |lat: f64, lon: f64| dem.height(lat, lon).ok();
    let vt = VehicleTerrain::new(&source, 100, Placement::Current).unwrap();
    let g = |lat: f64, lon: f64| dem.height(lat, lon).unwrap();
    let (a, b) = ((36.524167, -84.171667), (36.553333, -84.263333));
    let mut worst: f64 = 0.0;
    for k in 0..=400 {
        let t = k as f64 / 400.0;
        // Off the straight line a little, so that points fall anywhere in
        // their grid squares.
        let lat = a.0 + t * (b.0 - a.0) + 0.0004 * (k as f64 * 0.37).sin();
        let lon = a.1 + t * (b.1 - a.1);
        let (lat7, lon7) = ((lat * 1e7).round() as i64, (lon * 1e7).round() as i64);
        let want = reference::height(lat7, lon7, 100.0, &g);
        let got = vt
            .height_amsl(lat7 as f64 * 1e-7, lon7 as f64 * 1e-7)
            .unwrap();
        worst = worst.max((got - want).abs());
    }
    assert!(
        worst < 0.01,
        "largest difference from the reference {worst} m"
    );
    // Beyond the DEM there is no height, and none is invented.
    assert!(vt.height_amsl(0.0, 0.0).is_err());
}

/// A valley route whose AMSL plan runs near the 120 m ceiling: over the
/// valleys the vehicle's 100 m grid lies above the DEM, so the terrain-
/// frame legs as flown rise over the ceiling unless the plan lowers them.
#[test]
fn plan_in_the_terrain_frame_keeps_under_the_ceiling_as_flown() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let dem = root().join("missions/dem/jacksboro.tif");
    let toml = d.join("valley.toml");
    std::fs::write(
        &toml,
        format!(
            "start = {{ lat = 36.517457, lon = -84.372557, agl = 30.0 }}\n\
             goal = {{ lat = 36.561181, lon = -84.356013, agl = 30.0 }}\n\
             [terrain]\ndem = {:?}\n\
             [planner]\nh_safe = 30.0\nd_min = 50.0\nseed = 1\n\
             [vehicle]\nalt_ref = \"terrain\"\ncruise_speed = 12.0\n\
             max_climb_rate = 5.0\nmax_descent_rate = 3.0\nmax_alt_above_home = 1100.0\n",
            dem.display().to_string()
        ),
    )
    .unwrap();
    let out = run_in(
        &["plan", toml.to_str().unwrap(), "--out", "t", "--no-render"],
        d,
    );
    assert!(out.status.success(), "{}", text(&out));
    let ground = Ground::of(&d.join("t/plan.json"));
    let flown = flown_extremes(&d.join("t/mission.waypoints"), &ground);
    let lowest = flown.iter().map(|f| f.1 .0).fold(f64::INFINITY, f64::min);
    let highest = flown.iter().map(|f| f.2).fold(f64::NEG_INFINITY, f64::max);
    eprintln!("flown between {lowest:.2} and {highest:.2} m above the DEM");
    assert!(lowest >= 30.0 - 0.05, "{lowest}");
    assert!(highest <= 120.0 + 0.05, "{highest}");
}

/// The least flown clearance of the legs of `wpl` over a grid of
/// `spacing` metres by the independent reference: (item, clearance).
fn least_at(wpl: &Path, ground: &Ground, spacing: f64) -> (usize, f64) {
    flown_clearances_at(wpl, ground, spacing)
        .into_iter()
        .map(|(i, l)| (i, l.0))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

/// Whether the reference finds a leg short of h_safe (30 m) by more than
/// the metre sampling can differ by (`Some(true)`), every leg keeping it
/// (`Some(false)`), or a leg within that band (`None`: no verdict asserted).
fn short_at(wpl: &Path, ground: &Ground, spacing: f64) -> Option<bool> {
    let (_, least) = least_at(wpl, ground, spacing);
    if least < 30.0 - 0.1 {
        Some(true)
    } else if least >= 30.0 - 0.05 {
        Some(false)
    } else {
        None
    }
}

/// [`run_in`] killed after a minute: a link that hangs fails the test.
fn run_timed(args: &[&str], dir: &Path) -> std::process::Output {
    crate::common::run_limited(args, dir, std::time::Duration::from_secs(60))
}

/// A parameter file giving TERRAIN_SPACING `spacing`.
fn spacing_params(dir: &Path, spacing: u16) -> PathBuf {
    let p = dir.join(format!("spacing-{spacing}.param"));
    std::fs::write(&p, format!("TERRAIN_SPACING,{spacing}\n")).unwrap();
    p
}

/// A terrain-frame plan made at TERRAIN_SPACING 100 passes at 100; judged
/// at a parameter file's TERRAIN_SPACING the same mission passes or fails
/// as the independent reference over the DEM says, naming the short legs
/// and the grid; and over this DEM a finer and a coarser grid are not
/// both harmless.
#[test]
fn check_judges_terrain_frame_legs_at_the_parameter_files_terrain_spacing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (wpl, ground) = planned_in_terrain_frame(d, "");
    assert_eq!(short_at(&wpl, &ground, 100.0), Some(false));
    let c = run_in(&["check", wpl.to_str().unwrap()], d);
    assert!(c.status.success(), "{}", text(&c));
    let mut failed = Vec::new();
    for spacing in [30u16, 200] {
        let params = spacing_params(d, spacing);
        let c = run_in(
            &[
                "check",
                wpl.to_str().unwrap(),
                "--params",
                params.to_str().unwrap(),
            ],
            d,
        );
        let t = text(&c);
        let (item, least) = least_at(&wpl, &ground, f64::from(spacing));
        eprintln!("at {spacing} m: least flown clearance {least:.2} m on the leg to item {item}");
        match short_at(&wpl, &ground, f64::from(spacing)) {
            Some(true) => {
                failed.push(spacing);
                assert_eq!(c.status.code(), Some(1), "{spacing} m:\n{t}");
                assert!(t.contains(&format!("vehicle's {spacing} m grid")), "{t}");
                let line = t
                    .lines()
                    .find(|l| l.starts_with(&format!("item {item}: clearance above terrain")))
                    .unwrap_or_else(|| panic!("leg to item {item} ({least:.2} m) not named:\n{t}"));
                assert!(line.contains("short at lat "), "{line}");
            }
            Some(false) => assert!(c.status.success(), "{spacing} m:\n{t}"),
            None => {}
        }
    }
    assert!(
        !failed.is_empty(),
        "neither a 30 m nor a 200 m grid breaks the 100 m plan over this DEM"
    );
}

/// `[vehicle] terrain_spacing = SPACING`: the plan is repaired as flown
/// over a grid that fine and then keeps h_safe there by the independent
/// reference; plan.json records the spacing, so `dhole check`, and
/// export's terrain files, follow it.
fn plan_at_terrain_spacing(spacing: u16) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (wpl, ground) = planned_in_terrain_frame(d, &format!("terrain_spacing = {spacing}\n"));
    let (item, least) = least_at(&wpl, &ground, f64::from(spacing));
    eprintln!("at {spacing} m: least flown clearance {least:.3} m on the leg to item {item}");
    assert!(least >= 30.0 - 0.05, "{item}: {least}");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("t/plan.json")).unwrap()).unwrap();
    assert_eq!(plan["vehicle"]["terrain_spacing"], spacing);
    assert_eq!(plan["mission_check"]["passed"], true);
    let c = run_in(&["check", wpl.to_str().unwrap()], d);
    assert!(c.status.success(), "{}", text(&c));
    let e = run_in(
        &[
            "export",
            d.join("t/plan.json").to_str().unwrap(),
            "--format",
            "ardupilot-terrain",
            "-o",
            "sd",
        ],
        d,
    );
    assert!(e.status.success(), "{}", text(&e));
    assert!(
        text(&e).contains(&format!("at {spacing} m spacing")),
        "{}",
        text(&e)
    );
}

#[test]
fn plan_at_terrain_spacing_30_repairs_at_30_and_passes_at_30() {
    plan_at_terrain_spacing(30);
}

/// Over this DEM the 100 m plan falls short as flown over a 200 m grid
/// (see above): planned for one, it keeps h_safe over it.
#[test]
fn plan_at_terrain_spacing_200_repairs_at_200_and_passes_at_200() {
    plan_at_terrain_spacing(200);
}

/// The vehicle's own TERRAIN_SPACING at upload: a mock holding one at which
/// the 100 m plan fails as flown is refused before anything is sent (exit
/// 1, naming the spacing), `--force` sends it, and a mock at 100 takes it.
#[test]
fn upload_judges_terrain_frame_legs_at_the_vehicles_terrain_spacing() {
    use crate::common::link as link_common;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (wpl, ground) = planned_in_terrain_frame(d, "");
    let spacing = [30u16, 200]
        .into_iter()
        .find(|&s| short_at(&wpl, &ground, f64::from(s)) == Some(true))
        .expect("a spacing at which the 100 m plan is short as flown");
    let file = d.join("t/mission.plan");
    let store = d.join("held.plan");
    let upload = |param: &str, extra: &[&str]| {
        let _ = std::fs::remove_file(&store);
        let mock = link_common::mock(&[
            "--listen",
            "tcpin:127.0.0.1:0",
            "--store",
            store.to_str().unwrap(),
            "--param",
            param,
        ]);
        let mut args = vec!["upload", file.to_str().unwrap(), "--connect", &mock.connect];
        args.extend_from_slice(extra);
        let out = run_timed(&args, d);
        drop(mock);
        (out, store.exists())
    };
    let (out, sent) = upload(&format!("TERRAIN_SPACING={spacing}"), &[]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(!sent, "nothing may reach the vehicle:\n{t}");
    assert!(
        t.contains(&format!(
            "judged as flown over a {spacing} m grid: the vehicle's TERRAIN_SPACING"
        )),
        "{t}"
    );
    assert!(t.contains(&format!("vehicle's {spacing} m grid")), "{t}");
    assert!(t.contains("refused"), "{t}");
    let (out, sent) = upload(&format!("TERRAIN_SPACING={spacing}"), &["--force"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(sent && text(&out).contains("--force"), "{}", text(&out));
    let (out, sent) = upload("TERRAIN_SPACING=100", &[]);
    let t = text(&out);
    assert!(out.status.success(), "{t}");
    assert!(sent, "{t}");
    assert!(
        t.contains("judged as flown over a 100 m grid: the vehicle's TERRAIN_SPACING"),
        "{t}"
    );
}
