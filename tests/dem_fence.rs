//! Over a DEM, the obstacle file's no-fly zones join the geofence as
//! exclusion zones when the mission has a `[fence]`: the Jacksboro
//! village, a no-fly polygon in missions/jacksboro-obstacles.geojson.

use std::path::Path;

#[test]
fn no_fly_obstacles_become_exclusion_zones() {
    let missions = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions");
    let dir = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(missions.join("dem"), dir.path().join("dem")).unwrap();
        std::os::unix::fs::symlink(
            missions.join("jacksboro-obstacles.geojson"),
            dir.path().join("jacksboro-obstacles.geojson"),
        )
        .unwrap();
    }
    let text = std::fs::read_to_string(missions.join("jacksboro.toml")).unwrap() + "\n[fence]\n";
    let file = dir.path().join("fenced.toml");
    std::fs::write(&file, text).unwrap();
    let cfg = dhole::config::load(&file).expect("the fenced mission loads");
    let fence = cfg.fence().unwrap().expect("a fence");
    let names: Vec<&str> = fence.exclusion.iter().map(|z| z.name.as_str()).collect();
    assert!(names.contains(&"village"), "{names:?}");
    // Obstacles with a top (the mast, the hall) may be overflown: not fenced.
    assert!(
        !names.contains(&"ridge mast") && !names.contains(&"quarry hall"),
        "{names:?}"
    );
}
