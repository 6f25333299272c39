//! Over a DEM, the terrain dhole gives a vehicle is the ground: the
//! `.DAT` export and the terrain server of a plan of missions/jacksboro.toml
//! (SRTM, 236..1076 m) hold the DEM's heights, not the plan's empty
//! Gaussian terrain (which is the map datum, 0 m above home's level), and
//! refuse to invent heights where the DEM has none.

use dhole::apterrain::dat::{read_file, GridBlock};
use dhole::apterrain::{stored_height, BlockId, HeightSource, Placement, MUL_Y, SUBGRID};
use dhole::link::gcs::terrain::TerrainServer;
use dhole::link::MavMessage;
use dhole::plan::PlanRecord;
use dhole::terrain::dem::Dem;
use mavlink::dialects::ardupilotmega::TERRAIN_REQUEST_DATA;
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

#[test]
fn jacksboro_terrain_for_the_vehicle_is_the_dem() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mission = root().join("missions/jacksboro.toml");
    let out = dhole(&["plan", mission.to_str().unwrap(), "--out", "plan"], d);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let plan_json = d.join("plan/plan.json");
    let record: PlanRecord = serde_json::from_slice(&std::fs::read(&plan_json).unwrap()).unwrap();
    let dem_rec = record.terrain.dem.clone().unwrap();
    let dem = Dem::load(&dem_rec.file).unwrap();
    let truth = |lat: f64, lon: f64| dem.height(lat, lon).unwrap() + dem_rec.shift_m;

    // The .DAT files hold the DEM at every grid point.
    let out = dhole(
        &[
            "export",
            plan_json.to_str().unwrap(),
            "--format",
            "ardupilot-terrain",
            "-o",
            "dat",
        ],
        d,
    );
    let shown = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{shown}");
    assert!(shown.contains("heights AMSL from the DEM"), "{shown}");
    let bytes = std::fs::read(d.join("dat/N36W085.DAT")).unwrap();
    let blocks = read_file(&bytes, Placement::Current).unwrap();
    assert!(blocks.len() >= 9, "{}", blocks.len());
    let (mut lo, mut hi) = (i16::MAX, i16::MIN);
    for b in &blocks {
        assert!(b.complete(), "block {:?} has gaps inside the DEM", b.id);
        for gx in 0..28 {
            for gy in 0..32 {
                let h = b.height[gx][gy];
                lo = lo.min(h);
                hi = hi.max(h);
                let (lat, lon) = b.id.point(gx, gy);
                assert_eq!(h, stored_height(truth(lat, lon)), "{:?} ({gx}, {gy})", b.id);
            }
        }
    }
    assert!(
        lo >= 236 && hi <= 1076,
        "heights {lo}..{hi} m outside the DEM's 236..1076 m"
    );
    assert!(hi - lo > 400, "heights {lo}..{hi} m: no ridge");
    eprintln!(
        ".DAT over Jacksboro: {} blocks, heights {lo}..{hi} m",
        blocks.len()
    );

    // The server answers the DEM at the mast ridge.
    let heights = record.heights().unwrap();
    let (mlat, mlon) = (36.543125, -84.23125);
    let block = BlockId::containing(mlat, mlon, 100, Placement::Current);
    let mut server = TerrainServer::new(heights, 1000.0);
    let mut nearest = (f64::INFINITY, 0i16, 0.0);
    server.handle(&MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
        mask: (1u64 << 56) - 1,
        lat: block.lat,
        lon: block.lon,
        grid_spacing: 100,
    }));
    let mut t = 0.0;
    let mut sent = 0;
    while let Some(due) = server.next_due() {
        t = f64::max(t, due);
        let Some(MavMessage::TERRAIN_DATA(m)) = server.poll(t) else {
            continue;
        };
        sent += 1;
        let (x0, y0) = (
            (usize::from(m.gridbit) / MUL_Y) * SUBGRID,
            (usize::from(m.gridbit) % MUL_Y) * SUBGRID,
        );
        for x in 0..SUBGRID {
            for y in 0..SUBGRID {
                let (lat, lon) = block.point(x0 + x, y0 + y);
                let h = m.data[x * SUBGRID + y];
                assert_eq!(h, stored_height(truth(lat, lon)));
                let dist = ((lat - mlat) * 111_000.0).hypot((lon - mlon) * 89_000.0);
                if dist < nearest.0 {
                    nearest = (dist, h, truth(mlat, mlon));
                }
            }
        }
    }
    assert_eq!(sent, 56);
    let (dist, h, at_mast) = nearest;
    assert!(
        (f64::from(h) - at_mast).abs() < 40.0 && h > 800,
        "server says {h} m {dist:.0} m from the mast, the DEM {at_mast:.0} m at it"
    );
    eprintln!("server at the mast ridge: {h} m at the grid point {dist:.0} m away, DEM {at_mast:.1} m at the mast");

    // Beyond the DEM nothing is invented: a block 30 km east has no
    // sub-grid the server can send, and the file writer leaves it empty.
    let far = BlockId::containing(36.53, -83.8, 100, Placement::Current);
    let heights = record.heights().unwrap();
    assert!(heights.height_amsl(36.53, -83.8).is_none());
    let filled = GridBlock::fill(far, &heights);
    assert_eq!(filled.bitmap, 0);
    let mut server = TerrainServer::new(heights, 1000.0);
    server.handle(&MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
        mask: (1u64 << 56) - 1,
        lat: far.lat,
        lon: far.lon,
        grid_spacing: 100,
    }));
    assert!(server.poll(0.0).is_none());
    assert_eq!(server.stats().unavailable, 56);
}
