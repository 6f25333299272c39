//! The main job on real ground: `dhole plan missions/jacksboro.toml`, and
//! an independent recomputation of the mission's clearance from the
//! GeoTIFF itself (decoded with the `tiff` crate, georeferenced and
//! interpolated here, none of dhole's DEM code), along the legs of the
//! written mission.plan.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dhole(args: &[&str], dir: &Path) -> std::process::Output {
    crate::common::dhole()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run dhole")
}

/// The Jacksboro GeoTIFF as samples with its own georeferencing.
struct Raw {
    cols: usize,
    rows: usize,
    /// Longitude and latitude of the north-west pixel corner, degrees.
    west: f64,
    north: f64,
    step: [f64; 2],
    z: Vec<f64>,
}

impl Raw {
    fn read(path: &Path) -> Raw {
        use tiff::decoder::{Decoder, DecodingResult};
        use tiff::tags::Tag;
        let f = std::fs::File::open(path).unwrap();
        let mut d = Decoder::new(std::io::BufReader::new(f)).unwrap();
        let (w, h) = d.dimensions().unwrap();
        let tie = d.get_tag_f64_vec(Tag::ModelTiepointTag).unwrap();
        let scale = d.get_tag_f64_vec(Tag::ModelPixelScaleTag).unwrap();
        // The file says PixelIsArea (GTRasterTypeGeoKey 1025 = 1).
        let keys = d.get_tag_u16_vec(Tag::GeoKeyDirectoryTag).unwrap();
        let raster = keys[4..]
            .chunks(4)
            .find(|k| k[0] == 1025)
            .map(|k| k[3])
            .unwrap();
        assert_eq!(raster, 1);
        let DecodingResult::I16(v) = d.read_image().unwrap() else {
            panic!("int16 expected")
        };
        Raw {
            cols: w as usize,
            rows: h as usize,
            west: tie[3],
            north: tie[4],
            step: [scale[0], scale[1]],
            z: v.into_iter().map(f64::from).collect(),
        }
    }

    /// Bilinear height between the four pixel centres around (lat, lon).
    fn height(&self, lat: f64, lon: f64) -> f64 {
        let fx = (lon - self.west) / self.step[0] - 0.5;
        let fy = (self.north - lat) / self.step[1] - 0.5;
        assert!(
            fx >= 0.0 && fy >= 0.0 && fx <= (self.cols - 1) as f64 && fy <= (self.rows - 1) as f64
        );
        let i = (fx.floor() as usize).min(self.cols - 2);
        let j = (fy.floor() as usize).min(self.rows - 2);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let z = |c: usize, r: usize| self.z[r * self.cols + c];
        (1.0 - tx) * (1.0 - ty) * z(i, j)
            + tx * (1.0 - ty) * z(i + 1, j)
            + (1.0 - tx) * ty * z(i, j + 1)
            + tx * ty * z(i + 1, j + 1)
    }
}

/// Metres per degree of latitude and longitude at `lat` (WGS84 radii of
/// curvature).
fn metres_per_degree(lat: f64) -> [f64; 2] {
    let (a, e2) = (6_378_137.0f64, 0.006_694_379_990_14);
    let s = lat.to_radians().sin();
    let w = (1.0 - e2 * s * s).sqrt();
    let m = a * (1.0 - e2) / (w * w * w);
    let n = a / w;
    [m.to_radians(), (n * lat.to_radians().cos()).to_radians()]
}

/// A flight point: lat, lon, AMSL altitude.
type Point = [f64; 3];

/// The legs the vehicle flies, from a QGroundControl .plan: takeoff
/// straight up at home, then each positioned item; a LAND is flown at the
/// current altitude to above its point.
fn flight_points(plan: &serde_json::Value) -> (Point, Vec<Point>) {
    let m = &plan["mission"];
    let home = m["plannedHomePosition"].as_array().unwrap();
    let home = [
        home[0].as_f64().unwrap(),
        home[1].as_f64().unwrap(),
        home[2].as_f64().unwrap(),
    ];
    let mut pts: Vec<Point> = Vec::new();
    for it in m["items"].as_array().unwrap() {
        let cmd = it["command"].as_u64().unwrap();
        let frame = it["frame"].as_u64().unwrap();
        let p = it["params"].as_array().unwrap();
        let (lat, lon, alt) = (
            p[4].as_f64().unwrap_or(0.0),
            p[5].as_f64().unwrap_or(0.0),
            p[6].as_f64().unwrap_or(0.0),
        );
        let amsl = match frame {
            3 => home[2] + alt,
            0 => alt,
            other => panic!("frame {other} not expected from dhole plan's default"),
        };
        match cmd {
            22 => pts.push([home[0], home[1], amsl]),
            16 => pts.push([lat, lon, amsl]),
            21 => {
                let z = pts.last().unwrap()[2];
                pts.push([lat, lon, z]);
            }
            _ => {}
        }
    }
    (home, pts)
}

/// The least clearance above the ground and the mast along every leg
/// sampled at most `step` metres apart (and at both ends), and whether a
/// sample fell inside the village's no-fly polygon.
fn recompute(dem: &Raw, obstacles: &serde_json::Value, pts: &[Point], step: f64) -> (f64, bool) {
    let features = obstacles["features"].as_array().unwrap();
    let mast = features
        .iter()
        .find(|f| f["properties"]["name"] == "ridge mast")
        .unwrap();
    let c = &mast["geometry"]["coordinates"];
    let (mlon, mlat) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
    let r = mast["properties"]["radius_m"].as_f64().unwrap();
    let h = mast["properties"]["height_m"].as_f64().unwrap();
    let [my, mx] = metres_per_degree(mlat);
    // The mast's top: its height over the highest ground under its disc.
    let mut ground_max = f64::NEG_INFINITY;
    let n = (2.0 * r) as i32;
    for i in -n..=n {
        for j in -n..=n {
            let (dx, dy) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
            if dx.hypot(dy) <= r {
                ground_max = ground_max.max(dem.height(mlat + dy / my, mlon + dx / mx));
            }
        }
    }
    let mast_top = ground_max + h;
    let village = features
        .iter()
        .find(|f| f["properties"]["name"] == "village")
        .unwrap();
    let ring: Vec<[f64; 2]> = village["geometry"]["coordinates"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect();
    let in_village = |lon: f64, lat: f64| {
        let mut inside = false;
        for w in ring.windows(2) {
            let (a, b) = (w[0], w[1]);
            if (a[1] > lat) != (b[1] > lat)
                && lon < a[0] + (lat - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
            {
                inside = !inside;
            }
        }
        inside
    };
    let mut least = f64::INFINITY;
    let mut entered = false;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let [ky, kx] = metres_per_degree(a[0]);
        let len = ((b[0] - a[0]) * ky)
            .hypot((b[1] - a[1]) * kx)
            .hypot(b[2] - a[2]);
        let k = (len / step).ceil().max(1.0) as usize;
        for s in 0..=k {
            let t = s as f64 / k as f64;
            let (lat, lon, z) = (
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                a[2] + t * (b[2] - a[2]),
            );
            let mut clear = z - dem.height(lat, lon);
            if ((lat - mlat) * my).hypot((lon - mlon) * mx) < r {
                clear = clear.min(z - mast_top);
            }
            least = least.min(clear);
            entered |= in_village(lon, lat);
        }
    }
    (least, entered)
}

/// The greatest height above the DEM along every leg, sampled at most
/// `step` metres apart.
fn highest_agl(dem: &Raw, pts: &[Point], step: f64) -> f64 {
    let mut most = f64::NEG_INFINITY;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let [ky, kx] = metres_per_degree(a[0]);
        let len = ((b[0] - a[0]) * ky).hypot((b[1] - a[1]) * kx);
        let k = (len / step).ceil().max(1.0) as usize;
        for s in 0..=k {
            let t = s as f64 / k as f64;
            let (lat, lon) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            most = most.max(a[2] + t * (b[2] - a[2]) - dem.height(lat, lon));
        }
    }
    most
}

#[test]
fn jacksboro_is_planned_over_the_dem_and_checked_to_half_a_metre() {
    let out = tempfile::tempdir().unwrap();
    let mission = root().join("missions/jacksboro.toml");
    let started = std::time::Instant::now();
    let o = dhole(
        &[
            "plan",
            mission.to_str().unwrap(),
            "--out",
            out.path().to_str().unwrap(),
        ],
        out.path(),
    );
    let elapsed = started.elapsed();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("PASS"), "{stdout}");
    for f in [
        "plan.json",
        "mission.plan",
        "mission.waypoints",
        "overview.png",
    ] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
    eprintln!("dhole plan missions/jacksboro.toml took {elapsed:?}");

    let c = dhole(&["check", "mission.plan"], out.path());
    let text = String::from_utf8_lossy(&c.stdout);
    assert!(c.status.success(), "{text}");
    let reported: f64 = text
        .split("minimum clearance ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no minimum clearance in {text}"));

    // Each waypoint's height above the ground, as plan.json records it,
    // is the AMSL altitude minus the GeoTIFF's height at its position, to
    // within what measuring along home's vertical instead of the local one
    // makes of it (the verticals part by 1e-3 rad 7 km from home: 0.4 m
    // sideways 400 m up, a few centimetres of height on these slopes).
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("plan.json")).unwrap())
            .unwrap();
    let dem = Raw::read(&root().join("missions/dem/jacksboro.tif"));
    let mut worst: f64 = 0.0;
    for w in record["waypoints"].as_array().unwrap() {
        let (Some(lat), Some(lon), Some(amsl), Some(agl)) = (
            w["lat"].as_f64(),
            w["lon"].as_f64(),
            w["alt_amsl"].as_f64(),
            w["alt_terrain"].as_f64(),
        ) else {
            continue;
        };
        worst = worst.max((amsl - dem.height(lat, lon) - agl).abs());
    }
    eprintln!("waypoint heights above the ground: largest difference {worst:.3} m");
    assert!(
        worst < 0.25,
        "waypoint heights above the ground differ by up to {worst} m"
    );

    // In ArduPilot's terrain frame the same positions are judged as the
    // vehicle flies them, over its 100 m grid shifted by the reference
    // offset: the leg into the goal, held to the goal's 30 m, then comes
    // 2.8 m short, so the export is refused and nothing is written
    // (`dhole plan` with `alt_ref = "terrain"` raises the goal instead,
    // see tests/terrain_frame.rs).
    let e = dhole(
        &[
            "export",
            "plan.json",
            "--format",
            "plan",
            "--alt-ref",
            "terrain",
            "-o",
            "terrain.plan",
        ],
        out.path(),
    );
    let t = String::from_utf8_lossy(&e.stderr);
    assert_eq!(e.status.code(), Some(1), "{t}");
    assert!(t.contains("as flown in the terrain frame"), "{t}");
    assert!(!out.path().join("terrain.plan").exists());

    // The same mission written in AMSL is judged against the DEM with the
    // same clearance.
    {
        let alt_ref = "amsl";
        let file = format!("{alt_ref}.plan");
        let e = dhole(
            &[
                "export",
                "plan.json",
                "--format",
                "plan",
                "--alt-ref",
                alt_ref,
                "-o",
                &file,
            ],
            out.path(),
        );
        assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
        let c = dhole(&["check", &file], out.path());
        let t = String::from_utf8_lossy(&c.stdout);
        assert!(c.status.success(), "{alt_ref}: {t}");
        let m: f64 = t
            .split("minimum clearance ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap();
        assert!((m - reported).abs() < 0.02, "{alt_ref}: {m} vs {reported}");
    }

    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("mission.plan")).unwrap())
            .unwrap();
    let obstacles: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("missions/jacksboro-obstacles.geojson")).unwrap(),
    )
    .unwrap();
    // A waypoint moved into the village: both legs to and from it enter
    // the no-fly zone, and the check says so.
    let mut moved = plan.clone();
    let items = moved["mission"]["items"].as_array_mut().unwrap();
    let wp = items
        .iter_mut()
        .filter(|i| i["command"] == 16)
        .nth(2)
        .unwrap();
    wp["params"][4] = serde_json::json!(36.5290);
    wp["params"][5] = serde_json::json!(-84.1890);
    std::fs::write(
        out.path().join("moved.plan"),
        serde_json::to_string_pretty(&moved).unwrap(),
    )
    .unwrap();
    let c = dhole(&["check", "moved.plan"], out.path());
    let t = String::from_utf8_lossy(&c.stdout);
    assert_eq!(c.status.code(), Some(1), "{t}");
    assert_eq!(
        t.matches("enters no-fly zone \"village\"").count(),
        2,
        "{t}"
    );

    let (home, pts) = flight_points(&plan);
    // Home is the ground under the start.
    assert!(
        (home[2] - dem.height(home[0], home[1])).abs() < 0.01,
        "{home:?}"
    );
    // Every 5 m along every leg: h_safe (30 m) kept, the village avoided.
    let (at_5m, entered) = recompute(&dem, &obstacles, &pts, 5.0);
    assert!(!entered, "a leg enters the village's no-fly zone");
    assert!(
        at_5m >= 30.0 - 0.5,
        "least clearance {at_5m} m sampled every 5 m"
    );
    // Every 5 m along every leg: no higher than the default 120 m band
    // above the GeoTIFF's ground (the mast does not raise the ceiling).
    let highest = highest_agl(&dem, &pts, 5.0);
    assert!(
        highest <= 120.0 + 0.05,
        "a leg flies {highest} m above the ground"
    );
    // Sampled as densely as the check samples, the least clearance is the
    // check's own to within half a metre.
    let (dense, _) = recompute(&dem, &obstacles, &pts, 0.5);
    eprintln!(
        "least clearance: every 5 m {at_5m:.3} m, every 0.5 m {dense:.3} m, dhole check {reported:.3} m"
    );
    assert!(
        (dense - reported).abs() <= 0.5,
        "independent {dense} m vs dhole check {reported} m"
    );
}
