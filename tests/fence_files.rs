//! The fence and rally points in QGroundControl's .plan: a file written
//! the way QGroundControl writes one (tests/qgc_files/fence-rally.plan:
//! an inclusion polygon, an exclusion polygon, an exclusion circle, a
//! breach return point and two rally points) is read, written again, and
//! the `geoFence` and `rallyPoints` objects come back the same, key for
//! key and number for number.

use dhole::mission::formats::qgc_plan::read_plan_fence;
use dhole::mission::formats::qgc_plan::{read_plan, write_plan_with, QgcPlanOptions};
use serde_json::Value;
use std::path::Path;

fn fixture() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/qgc_files/fence-rally.plan"),
    )
    .unwrap()
}

/// JSON equality with every number compared as a float (QGroundControl
/// writes 30 where we write 30.0).
fn same(a: &Value, b: &Value, at: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{at}: {x} != {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths differ");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                same(x, y, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            let kx: Vec<&String> = x.keys().collect();
            let ky: Vec<&String> = y.keys().collect();
            assert_eq!(kx, ky, "{at}: keys differ");
            for (k, v) in x {
                same(v, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn a_qgc_plan_with_fence_and_rally_round_trips() {
    let text = fixture();
    let (fence, rally) = read_plan_fence(&text).unwrap();
    assert_eq!(fence.polygons.len(), 2);
    assert!(fence.polygons[0].inclusion && !fence.polygons[1].inclusion);
    assert_eq!(fence.polygons[0].vertices[1], [-35.364, 149.167]);
    assert_eq!(fence.circles.len(), 1);
    assert_eq!(fence.circles[0].radius_m, 15.0);
    assert_eq!(fence.breach_return, Some([-35.3632, 149.1651, 30.0]));
    assert_eq!(rally.len(), 2);
    assert_eq!(
        (rally[1].lat, rally[1].lon, rally[1].alt_rel),
        (-35.3626, 149.1652, 40.5)
    );
    fence.validate().unwrap();

    let mission = read_plan(&text).unwrap();
    let mut out = Vec::new();
    write_plan_with(
        &mut out,
        &mission,
        &QgcPlanOptions::for_mission(&mission),
        &fence,
        &rally,
    )
    .unwrap();
    let written: Value = serde_json::from_slice(&out).unwrap();
    let original: Value = serde_json::from_str(&text).unwrap();
    same(&written["geoFence"], &original["geoFence"], "geoFence");
    same(
        &written["rallyPoints"],
        &original["rallyPoints"],
        "rallyPoints",
    );
    // And it reads back to the same model.
    let again = read_plan_fence(std::str::from_utf8(&out).unwrap()).unwrap();
    assert_eq!(again, (fence, rally));
}

#[test]
fn fence_errors_name_the_key() {
    let text = fixture();
    let bad = text.replacen("\"version\": 1", "\"version\": 3", 1);
    let e = read_plan_fence(&bad).unwrap_err().to_string();
    assert!(e.contains("geoFence.circles[0].version"), "{e}");
    let bad = text.replace("\"radius\": 15", "\"radius\": -1");
    let e = read_plan_fence(&bad).unwrap_err().to_string();
    assert!(e.contains("geoFence.circles[0].circle.radius"), "{e}");
    let bad = text.replace("40.5", "\"high\"");
    let e = read_plan_fence(&bad).unwrap_err().to_string();
    assert!(e.contains("rallyPoints.points[1]"), "{e}");
    // QGroundControl ignores a version-1 fence; so do we.
    let old = text.replace(
        "\"version\": 2\n    },\n    \"groundStation\"",
        "\"version\": 1\n    },\n    \"groundStation\"",
    );
    assert_ne!(old, text);
    assert!(read_plan_fence(&old).unwrap().0.is_empty());
    // A bow-tie polygon is refused by validation, naming it.
    let bow = text.replace(
        "[\n                        -35.364,\n                        149.167\n                    ],\n                    [\n                        -35.362,\n                        149.167\n                    ]",
        "[\n                        -35.362,\n                        149.167\n                    ],\n                    [\n                        -35.364,\n                        149.167\n                    ]",
    );
    assert_ne!(bow, text);
    let (fence, _) = read_plan_fence(&bow).unwrap();
    let e = fence.validate().unwrap_err().to_string();
    assert!(
        e.contains("geoFence.polygons[0]") && e.contains("self-intersecting"),
        "{e}"
    );
}
