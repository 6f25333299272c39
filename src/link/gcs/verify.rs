//! Does the vehicle hold the mission we sent? Compares the uploaded raw
//! mission with the one downloaded back, every field of every item.
//!
//! The sent item is first put through the storage rules of the vehicle's
//! firmware ([`storage`](crate::link::storage)): what an ArduPilot vehicle does
//! not keep (a waypoint's acceptance radius, a takeoff's NaN yaw) is
//! expected back as the firmware gives it. Everything else must match:
//! - command and autocontinue, exactly;
//! - frame, with the _INT frames 5/6/11 equal to 0/3/10; an item without a
//!   position (RTL, DO_*) may come back in MAV_FRAME_MISSION (2) whatever
//!   frame it went out in (PX4 does that), as the frame means nothing there;
//! - latitude and longitude to one unit of MISSION_ITEM_INT (1e-7 degree;
//!   PX4 may truncate by that much); x/y of an item without a position as
//!   the integers MISSION_ITEM_INT carries;
//! - the altitude (z, param7) to 1.1 cm (ArduPilot keeps whole centimetres);
//! - param1..param4 as the f32 the message carries (NaN equal to NaN), to
//!   1e-4 or 1e-6 relative, whichever is larger.
//!
//! mission_type is MISSION for every stored item by construction: the
//! download takes no item of another type. Home is not compared: ArduPilot
//! overwrites seq 0 with its own home.
//!
//! Items are numbered as `dhole check` numbers them: 1 is the first item.

use crate::link::items::{deg_to_e7, has_position, normalise_frame};
use crate::link::storage::{stored_item, List};
use crate::mission::raw::{Firmware, RawItem, RawMission};
use std::fmt;

/// One difference between the sent and the stored mission.
#[derive(Debug, Clone, PartialEq)]
pub enum Mismatch {
    /// The vehicle holds a different number of items.
    Count {
        /// Items sent (without home).
        sent: usize,
        /// Items stored (without home).
        stored: usize,
    },
    /// An item differs in one field.
    Field {
        /// Item number as `dhole check` gives it (1 = first item; home is 0).
        item: usize,
        /// Which field: command, frame, lat, lon, alt, param1..param4,
        /// autocontinue.
        field: &'static str,
        /// What the vehicle should hold: what we sent, as its firmware stores it.
        sent: String,
        /// What the vehicle holds.
        stored: String,
    },
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mismatch::Count { sent, stored } => {
                write!(f, "the vehicle holds {stored} items, {sent} were sent")
            }
            Mismatch::Field {
                item,
                field,
                sent,
                stored,
            } => {
                write!(
                    f,
                    "item {item}: {field} is {stored} on the vehicle, {sent} expected"
                )
            }
        }
    }
}

/// How many units of 1e-7 degree (MISSION_ITEM_INT's resolution) apart.
fn e7_apart(a: f64, b: f64) -> i64 {
    (i64::from(deg_to_e7(a)) - i64::from(deg_to_e7(b))).abs()
}
// ArduPilot stores altitudes in whole centimetres (and may truncate).
const ALT_TOL: f32 = 0.011;

fn same_param(a: f32, b: f32) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1.0e-4_f32.max(1.0e-6 * a.abs())
}

fn compare_item(index: usize, a: &RawItem, b: &RawItem, out: &mut Vec<Mismatch>) {
    let mut diff = |field: &'static str, sent: String, stored: String| {
        out.push(Mismatch::Field {
            item: index + 1,
            field,
            sent,
            stored,
        })
    };
    if a.command != b.command {
        diff("command", a.command.to_string(), b.command.to_string());
        return;
    }
    let positional = has_position(a.command);
    let (fa, fb) = (normalise_frame(a.frame), normalise_frame(b.frame));
    if fa != fb && (positional || fb != 2) {
        diff("frame", a.frame.to_string(), b.frame.to_string());
    }
    if positional {
        if e7_apart(a.lat, b.lat) > 1 {
            diff("lat", format!("{:.7}", a.lat), format!("{:.7}", b.lat));
        }
        if e7_apart(a.lon, b.lon) > 1 {
            diff("lon", format!("{:.7}", a.lon), format!("{:.7}", b.lon));
        }
    } else {
        // x and y are plain integers in MISSION_ITEM_INT here.
        if a.lat.round() != b.lat.round() {
            diff("param5", a.lat.to_string(), b.lat.to_string());
        }
        if a.lon.round() != b.lon.round() {
            diff("param6", a.lon.to_string(), b.lon.to_string());
        }
    }
    if !((a.alt - b.alt).abs() <= ALT_TOL || a.alt.is_nan() && b.alt.is_nan()) {
        diff("alt", a.alt.to_string(), b.alt.to_string());
    }
    const NAMES: [&str; 4] = ["param1", "param2", "param3", "param4"];
    for (k, name) in NAMES.iter().enumerate() {
        let (p, q) = (a.params[k], b.params[k]);
        if !same_param(p, q) {
            diff(name, p.to_string(), q.to_string());
        }
    }
    if a.autocontinue != b.autocontinue {
        diff(
            "autocontinue",
            u8::from(a.autocontinue).to_string(),
            u8::from(b.autocontinue).to_string(),
        );
    }
}

/// Every difference between `sent` and `stored` (the firmware of `stored`
/// says what it keeps); empty means verified.
pub fn compare(sent: &RawMission, stored: &RawMission) -> Vec<Mismatch> {
    compare_list(stored.firmware, List::Mission, &sent.items, &stored.items)
}

/// Every difference between the items sent to one of a vehicle's lists and
/// the items downloaded back from it, `firmware` saying what it keeps.
pub fn compare_list(
    firmware: Firmware,
    list: List,
    sent: &[RawItem],
    stored: &[RawItem],
) -> Vec<Mismatch> {
    let mut out = Vec::new();
    if sent.len() != stored.len() {
        out.push(Mismatch::Count {
            sent: sent.len(),
            stored: stored.len(),
        });
    }
    for (i, (a, b)) in sent.iter().zip(stored).enumerate() {
        let expected = stored_item(firmware, list, a);
        compare_item(i, &expected, b, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::items::tests::sample;
    use crate::link::storage::stored_mission;
    use crate::mission::raw::Firmware;

    #[test]
    fn int_and_plain_frames_are_equal() {
        let a = sample(Firmware::Px4, 3);
        let mut b = stored_mission(&a);
        for it in &mut b.items {
            it.frame = match it.frame {
                0 => 5,
                3 => 6,
                f => f,
            };
        }
        assert!(compare(&a, &b).is_empty());
    }

    #[test]
    fn finds_moved_waypoint_changed_command_and_missing_item() {
        let a = sample(Firmware::ArduPilot, 3);
        let mut b = stored_mission(&a);
        b.items[2].lat += 3.0e-7;
        let m = compare(&a, &b);
        assert_eq!(m.len(), 1);
        assert!(matches!(
            m[0],
            Mismatch::Field {
                item: 3,
                field: "lat",
                ..
            }
        ));
        let mut b = stored_mission(&a);
        b.items[1].command = 19;
        assert!(matches!(
            compare(&a, &b)[0],
            Mismatch::Field {
                field: "command",
                ..
            }
        ));
        let mut b = stored_mission(&a);
        b.items.pop();
        assert!(matches!(
            compare(&a, &b)[0],
            Mismatch::Count { sent: 6, stored: 5 }
        ));
        let mut b = stored_mission(&a);
        b.items[1].frame = 10;
        assert!(matches!(
            compare(&a, &b)[0],
            Mismatch::Field { field: "frame", .. }
        ));
    }

    #[test]
    fn one_unit_of_1e7_is_tolerated_home_is_ignored() {
        let a = sample(Firmware::ArduPilot, 3);
        let mut b = stored_mission(&a);
        b.items[2].lon += 1.0e-7;
        b.home = None;
        assert!(compare(&a, &b).is_empty());
        // ArduPilot drops a waypoint's acceptance radius, pass radius and
        // yaw: the mission sent, compared as it came back, passes.
        assert_eq!(b.items[1].params[1], 0.0);
        assert!(a.items[1].params[1] != 0.0);
    }

    #[test]
    fn any_changed_param_or_flag_is_a_mismatch() {
        for fw in [Firmware::ArduPilot, Firmware::Px4] {
            let a = sample(fw, 3);
            for (k, field) in ["param1", "param2", "param3", "param4"].iter().enumerate() {
                let mut b = stored_mission(&a);
                b.items[2].params[k] = 30.0;
                let m = compare(&a, &b);
                assert!(
                    matches!(&m[..], [Mismatch::Field { item: 3, field: f, .. }] if f == field),
                    "{fw:?} {field}: {m:?}"
                );
            }
            let mut b = stored_mission(&a);
            b.items[0].autocontinue = false;
            assert!(matches!(
                &compare(&a, &b)[..],
                [Mismatch::Field {
                    item: 1,
                    field: "autocontinue",
                    ..
                }]
            ));
            // A NaN yaw that comes back as a number was changed.
            let mut b = stored_mission(&a);
            b.items[0].params[3] = 5.0;
            assert_eq!(compare(&a, &b).len(), 1, "{fw:?}");
        }
    }

    #[test]
    fn ardupilot_centimetre_altitudes_pass_a_2_cm_change_does_not() {
        let mut a = sample(Firmware::ArduPilot, 2);
        a.items[1].alt = 54.980_3;
        let mut b = stored_mission(&a);
        b.items[1].alt = 54.98;
        assert!(compare(&a, &b).is_empty());
        b.items[1].alt = 55.0;
        assert!(matches!(
            compare(&a, &b)[0],
            Mismatch::Field { field: "alt", .. }
        ));
    }

    #[test]
    fn ardupilot_storage_is_expected_but_a_real_difference_still_fails() {
        let a = sample(Firmware::ArduPilot, 3);
        // As sent (NaN yaws, acceptance radii) is not what ArduPilot holds.
        assert!(!compare(&a, &a).is_empty());
        let b = stored_mission(&a);
        assert!(compare(&a, &b).is_empty());
        // A changed acceptance radius comes back 0 on ArduPilot whatever
        // was sent; a changed hold time or position does not.
        let mut c = b.clone();
        c.items[1].params[0] = 5.0;
        assert!(matches!(
            &compare(&a, &c)[..],
            [Mismatch::Field {
                item: 2,
                field: "param1",
                ..
            }]
        ));
        let mut c = b.clone();
        c.items[1].alt += 0.5;
        assert!(matches!(
            &compare(&a, &c)[..],
            [Mismatch::Field {
                item: 2,
                field: "alt",
                ..
            }]
        ));
        let mut c = b.clone();
        c.items[0].params[3] = f32::NAN;
        assert_eq!(
            compare(&a, &c).len(),
            1,
            "a takeoff yaw kept as NaN is not ArduPilot's"
        );
    }

    #[test]
    fn speed_change_is_compared_by_its_params() {
        let a = sample(Firmware::Px4, 1);
        let mut b = stored_mission(&a);
        let i = b.items.iter().position(|it| it.command == 178).unwrap();
        b.items[i].params[1] = 9.0;
        assert!(matches!(
            compare(&a, &b)[0],
            Mismatch::Field {
                field: "param2",
                ..
            }
        ));
    }
}
