//! Why a ground-station transaction fails ([`ProtocolError`]), and the
//! vehicle's MAV_MISSION_RESULT verdicts by name and meaning. Names are
//! common.xml's (`MAV_MISSION_DENIED`), so what the user reads matches the
//! spec and the autopilots' logs; [`parse_result`] takes back every name
//! [`result_name`] gives, with or without the `MAV_MISSION_` prefix, in any
//! case, or the number.

use mavlink::dialects::ardupilotmega::MavMissionResult;

/// Why a transaction failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ProtocolError {
    /// The vehicle ended the transfer with an error MISSION_ACK.
    #[error("the vehicle rejected the {operation}: {} ({})", result_name(*.result), result_meaning(*.result))]
    Rejected {
        /// upload, download or clear.
        operation: &'static str,
        /// The MAV_MISSION_RESULT it sent.
        result: MavMissionResult,
    },
    /// Every item went out but the vehicle's verdict never came (the final
    /// ACK was lost, and ArduPilot answers the repeated last item with
    /// MAV_MISSION_ERROR because its upload is over): only a download can
    /// tell what the vehicle holds.
    #[error("the vehicle took every item but did not confirm the upload: {detail}")]
    Unconfirmed {
        /// What happened instead of the ACK.
        detail: String,
    },
    /// The vehicle kept requesting items far beyond what the mission needs.
    #[error("the vehicle requested items {requests} times for a {count}-item upload without accepting it; giving up")]
    Runaway {
        /// Requests answered.
        requests: u32,
        /// Items in the upload.
        count: u16,
    },
    /// The vehicle announced more items than a mission may hold.
    #[error("the vehicle reports {count} items in its list; at most {limit} are read")]
    TooManyItems {
        /// The count in its MISSION_COUNT.
        count: u16,
        /// The most items read.
        limit: usize,
    },
    /// The transfer went on past its overall deadline (scaled to the
    /// item count), however often the vehicle answered.
    #[error("the {operation} of {count} items did not finish within its deadline of {seconds:.0} s ({done} items received)")]
    Deadline {
        /// upload, download or clear.
        operation: &'static str,
        /// Items announced.
        count: u16,
        /// Items received when it ran out.
        done: usize,
        /// The deadline, seconds.
        seconds: f64,
    },
    /// No answer after every retry.
    #[error("no {waiting_for} from the vehicle after {attempts} attempts of {timeout_ms} ms each")]
    Timeout {
        /// The message we were waiting for.
        waiting_for: String,
        /// Sends made (first try plus retries).
        attempts: u8,
        /// The per-attempt timeout.
        timeout_ms: u64,
    },
}

/// A MAV_MISSION_RESULT as its name in common.xml, e.g. `MAV_MISSION_DENIED`.
pub fn result_name(r: MavMissionResult) -> String {
    format!("{r:?}")
}

/// Every MAV_MISSION_RESULT, in number order.
pub(crate) fn all_results() -> impl Iterator<Item = MavMissionResult> {
    (0u32..=15).filter_map(<MavMissionResult as num_traits::FromPrimitive>::from_u32)
}

/// Parse `MAV_MISSION_DENIED`, `DENIED` (any case) or `14`.
pub fn parse_result(s: &str) -> Option<MavMissionResult> {
    if let Ok(n) = s.parse::<u32>() {
        return <MavMissionResult as num_traits::FromPrimitive>::from_u32(n);
    }
    let want = s.to_ascii_uppercase();
    all_results().find(|r| {
        let name = result_name(*r);
        name == want || name.strip_prefix("MAV_MISSION_") == Some(want.as_str())
    })
}

/// What a MAV_MISSION_RESULT means, in a few words for the user.
pub(crate) fn result_meaning(r: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match r {
        MAV_MISSION_ACCEPTED => "accepted",
        MAV_MISSION_ERROR => "generic error",
        MAV_MISSION_UNSUPPORTED_FRAME => "a coordinate frame is not supported",
        MAV_MISSION_UNSUPPORTED => "a command is not supported",
        MAV_MISSION_NO_SPACE => "the mission does not fit in the vehicle's storage",
        MAV_MISSION_INVALID => "a parameter is invalid",
        MAV_MISSION_INVALID_PARAM1 => "param1 is invalid",
        MAV_MISSION_INVALID_PARAM2 => "param2 is invalid",
        MAV_MISSION_INVALID_PARAM3 => "param3 is invalid",
        MAV_MISSION_INVALID_PARAM4 => "param4 is invalid",
        MAV_MISSION_INVALID_PARAM5_X => "x / latitude is invalid",
        MAV_MISSION_INVALID_PARAM6_Y => "y / longitude is invalid",
        MAV_MISSION_INVALID_PARAM7 => "z / altitude is invalid",
        MAV_MISSION_INVALID_SEQUENCE => "an item arrived out of sequence",
        MAV_MISSION_DENIED => "the vehicle is busy, e.g. another ground station is uploading",
        MAV_MISSION_OPERATION_CANCELLED => "the vehicle cancelled the transfer",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_names_parse_both_ways() {
        assert_eq!(
            parse_result("MAV_MISSION_DENIED"),
            Some(MavMissionResult::MAV_MISSION_DENIED)
        );
        assert_eq!(
            parse_result("invalid_param5_x"),
            Some(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(
            parse_result("13"),
            Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        assert_eq!(parse_result("NOPE"), None);
        assert_eq!(all_results().count(), 16);
    }
}
