//! Whether a mission fits in the vehicle's mission storage, judged at plan
//! time so a long route is not first refused at upload.
//!
//! The count is the one the upload sends (MISSION_COUNT): the items, and
//! on ArduPilot the home item at seq 0 too. What a vehicle holds:
//!
//! - ArduPilot stores each command in 15 bytes of its mission storage area
//!   (after a 4-byte header), so the room follows the board's storage:
//!   ArduCopter's layout gives 303 commands on 4 KiB boards and 718 on
//!   Pixhawk-class boards; boards with more storage, or a mission kept on
//!   the SD card (`BRD_SD_MISSION`), hold more. A mission that does not
//!   fit is refused with MAV_MISSION_NO_SPACE.
//! - PX4 keeps missions in its dataman: 2000 items on most boards
//!   (`NUM_MISSIONS_SUPPORTED`), 50 on memory-constrained ones, as many as
//!   MAVLink counts on SITL.
//!
//! `vehicle.mission_capacity` gives the vehicle's own room: a mission
//! needing more is a violation, so `dhole plan` refuses it (exit 1, no
//! mission written). Without it, a mission above the firmware's usual room
//! ([`usual_room`]) is planned with a warning.

use super::check::{Rule, Violation};
use super::limits::VehicleConfig;
use super::raw::{Firmware, RawMission};

/// Items the upload of `raw` counts (MISSION_COUNT).
pub(crate) fn upload_count(raw: &RawMission) -> usize {
    raw.items.len() + usize::from(raw.firmware == Firmware::ArduPilot)
}

/// The room most vehicles of `firmware` have, in upload items: ArduCopter
/// on a Pixhawk-class board (718 commands, home included) and PX4's
/// dataman on most boards (2000); None for a generic MAVLink vehicle.
pub(crate) fn usual_room(firmware: Firmware) -> Option<usize> {
    match firmware {
        Firmware::ArduPilot => Some(718),
        Firmware::Px4 => Some(2000),
        Firmware::Generic => None,
    }
}

/// The violation of `vehicle.mission_capacity` by `raw`, if it is set and
/// the mission needs more.
pub(crate) fn capacity_violation(raw: &RawMission, vehicle: &VehicleConfig) -> Option<Violation> {
    let capacity = vehicle.mission_capacity?;
    let count = upload_count(raw);
    (count > capacity as usize).then(|| Violation {
        item: raw.items.len(),
        rule: Rule::MissionCapacity,
        measured: count as f64,
        limit: f64::from(capacity),
        detail: format!(
            "the mission needs {count} items{}, more than vehicle.mission_capacity = {capacity}: \
             the vehicle would refuse the upload (MAV_MISSION_NO_SPACE, the mission does not \
             fit in the vehicle's storage); plan a shorter route or one over smoother ground, \
             or raise vehicle.chord_tolerance",
            home_note(raw.firmware)
        ),
    })
}

/// A warning for a mission above the firmware's usual room when the
/// vehicle's own capacity is not given (None when it is, or when the
/// mission fits).
pub fn capacity_warning(raw: &RawMission, vehicle: &VehicleConfig) -> Option<String> {
    if vehicle.mission_capacity.is_some() {
        return None;
    }
    let count = upload_count(raw);
    let room = usual_room(raw.firmware)?;
    (count > room).then(|| {
        let holds = match raw.firmware {
            Firmware::ArduPilot => {
                "ArduCopter holds 718 on Pixhawk-class boards and 303 on 4 KiB ones; \
                 boards with more storage or BRD_SD_MISSION hold more"
            }
            Firmware::Px4 | Firmware::Generic => {
                "PX4 holds 2000 on most boards and 50 on memory-constrained ones"
            }
        };
        format!(
            "the mission needs {count} items{}: {holds}. A vehicle without room refuses the \
             upload (MAV_MISSION_NO_SPACE); set vehicle.mission_capacity to the vehicle's room \
             to have dhole plan refuse a mission that does not fit",
            home_note(raw.firmware)
        )
    })
}

fn home_note(firmware: Firmware) -> &'static str {
    match firmware {
        Firmware::ArduPilot => " (home at seq 0 included)",
        Firmware::Px4 | Firmware::Generic => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::raw::RawItem;

    fn mission(firmware: Firmware, n: usize) -> RawMission {
        let item = RawItem {
            command: 16,
            frame: 3,
            params: [0.0; 4],
            lat: 47.0,
            lon: 8.0,
            alt: 10.0,
            autocontinue: true,
        };
        RawMission {
            firmware,
            home: None,
            items: vec![item; n],
        }
    }

    #[test]
    fn arducopter_counts_home_against_the_capacity() {
        let v = VehicleConfig {
            mission_capacity: Some(100),
            ..VehicleConfig::default()
        };
        assert_eq!(
            capacity_violation(&mission(Firmware::ArduPilot, 99), &v),
            None
        );
        let over = capacity_violation(&mission(Firmware::ArduPilot, 100), &v).expect("over");
        assert_eq!(
            (over.rule, over.item, over.measured),
            (Rule::MissionCapacity, 100, 101.0)
        );
        let text = over.to_string();
        assert!(
            text.contains("101 items (home at seq 0 included)"),
            "{text}"
        );
        assert!(text.contains("MAV_MISSION_NO_SPACE"), "{text}");
        // PX4 counts no home item.
        let px4 = VehicleConfig {
            firmware: Firmware::Px4,
            ..v
        };
        assert_eq!(capacity_violation(&mission(Firmware::Px4, 100), &px4), None);
        assert!(capacity_violation(&mission(Firmware::Px4, 101), &px4).is_some());
    }

    #[test]
    fn without_a_capacity_only_a_mission_above_the_usual_room_warns() {
        let v = VehicleConfig::default();
        assert_eq!(
            capacity_violation(&mission(Firmware::ArduPilot, 5000), &v),
            None
        );
        assert_eq!(
            capacity_warning(&mission(Firmware::ArduPilot, 717), &v),
            None
        );
        let w = capacity_warning(&mission(Firmware::ArduPilot, 718), &v).expect("warns");
        assert!(
            w.contains("719 items") && w.contains("vehicle.mission_capacity"),
            "{w}"
        );
        assert_eq!(capacity_warning(&mission(Firmware::Px4, 2000), &v), None);
        assert!(capacity_warning(&mission(Firmware::Px4, 2001), &v).is_some());
        // A given capacity replaces the warning.
        let set = VehicleConfig {
            mission_capacity: Some(10_000),
            ..v
        };
        assert_eq!(
            capacity_warning(&mission(Firmware::ArduPilot, 5000), &set),
            None
        );
    }
}
