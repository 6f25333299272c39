//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>):
//! keys, and the signer that stamps, signs and checks frames.
//!
//! A key file holds the 32-byte secret in one of two forms:
//! - exactly 32 bytes, the raw secret;
//! - 64 hexadecimal characters (upper or lower case), optionally surrounded
//!   by whitespace / a trailing newline, e.g. made with
//!   `openssl rand -hex 32 > mission.key`.
//!
//! A key file larger than [`MAX_KEY_FILE_BYTES`] is refused before it is
//! read.
//!
//! [`Signer`] does the signing itself (SHA-256 over the frame and a 48-bit
//! timestamp in 10 us since 2015-01-01, the frame hashing being
//! rust-mavlink's). With a key, everything sent is signed and a frame is
//! accepted only when it is signed with the same key, its timestamp is newer
//! than the last one accepted from its (link, system, component) stream, a
//! new stream starts no more than a minute behind our clock, and it is no
//! more than [`MAX_AHEAD_10US`] ahead of our clock. That last rule is what
//! keeps one wrongly stamped frame from locking a link: a frame from the
//! future is dropped, and nothing of it is kept.
//!
//! Timestamps across runs: our own timestamp is the system clock, strictly
//! increasing within a run, and never taken over from a peer. `dhole`
//! (upload, download, clear) keeps nothing between runs: its next run's
//! clock is later than the last run's stamps as long as the system clock
//! does not step back. The mock autopilot can persist its state
//! ([`SignerState`]: its own timestamp and the last timestamp of every
//! stream), so that after a restart a replay of frames it already
//! accepted is still refused.

use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, Message};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Largest key file read, bytes: a key is 32 raw bytes or 64 hex
/// characters and a line break; anything bigger is not a key.
pub(crate) const MAX_KEY_FILE_BYTES: u64 = 1024;

/// How far ahead of our clock (10 us units: one minute) a peer's signing
/// timestamp may be before its frame is dropped.
pub(crate) const MAX_AHEAD_10US: u64 = 60 * 100_000;

/// Signing timestamps are 48-bit: every one is below this.
pub(crate) const MAX_TIMESTAMP: u64 = 1 << 48;

/// How far behind the newest timestamp we know (10 us units: one minute)
/// the first frame of a stream may be, as the MAVLink spec recommends.
const NEW_STREAM_BEHIND_10US: u64 = 60 * 100_000;

/// Added to every persisted timestamp on load (10 us units: 200 ms, four
/// times the mock's save interval): frames accepted after the last save,
/// before a crash, are still refused as replays.
const RESTORE_MARGIN_10US: u64 = 20_000;

/// A 32-byte MAVLink 2 signing secret.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey(pub [u8; 32]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never print the secret.
        f.write_str("SigningKey(..)")
    }
}

/// Why a key file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SigningError {
    /// The file could not be read.
    #[error("signing key {}: {source}", path.display())]
    Read {
        /// The key file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is neither 32 raw bytes nor 64 hex characters.
    #[error("signing key {}: expected 32 raw bytes or 64 hexadecimal characters, found {len} bytes{hint}", path.display())]
    Format {
        /// The key file.
        path: PathBuf,
        /// Its length in bytes.
        len: usize,
        /// Extra detail, e.g. the offending character.
        hint: String,
    },
    /// The file is larger than any key file.
    #[error("signing key {}: larger than {limit} bytes, not a key file (expected 32 raw bytes or 64 hexadecimal characters)", path.display())]
    TooLarge {
        /// The key file.
        path: PathBuf,
        /// [`MAX_KEY_FILE_BYTES`].
        limit: u64,
    },
    /// A signing state file could not be read, parsed or written.
    #[error("signing state {}: {reason}", path.display())]
    State {
        /// The state file.
        path: PathBuf,
        /// Line and reason, or the I/O error.
        reason: String,
    },
}

fn hex_value(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

impl SigningKey {
    /// Parse the contents of a key file (see the module docs for the format).
    pub(crate) fn from_bytes(path: &Path, bytes: &[u8]) -> Result<SigningKey, SigningError> {
        if bytes.len() == 32 {
            let mut k = [0u8; 32];
            k.copy_from_slice(bytes);
            return Ok(SigningKey(k));
        }
        let text = bytes.trim_ascii();
        let bad = |hint: String| SigningError::Format {
            path: path.to_path_buf(),
            len: bytes.len(),
            hint,
        };
        if text.len() != 64 {
            return Err(bad(String::new()));
        }
        let mut k = [0u8; 32];
        for (i, pair) in text.chunks(2).enumerate() {
            match (hex_value(pair[0]), hex_value(pair[1])) {
                (Some(h), Some(l)) => k[i] = h << 4 | l,
                _ => {
                    return Err(bad(format!(
                        " (not hexadecimal at character {})",
                        2 * i + 1
                    )))
                }
            }
        }
        Ok(SigningKey(k))
    }

    /// Read and parse a key file (at most [`MAX_KEY_FILE_BYTES`]).
    pub fn load(path: &Path) -> Result<SigningKey, SigningError> {
        use std::io::Read;
        let read = |source| SigningError::Read {
            path: path.to_path_buf(),
            source,
        };
        let mut bytes = Vec::new();
        crate::util::input::open_regular_file(path)
            .map_err(read)?
            .take(MAX_KEY_FILE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(read)?;
        if bytes.len() as u64 > MAX_KEY_FILE_BYTES {
            return Err(SigningError::TooLarge {
                path: path.to_path_buf(),
                limit: MAX_KEY_FILE_BYTES,
            });
        }
        SigningKey::from_bytes(path, &bytes)
    }
}

/// Our clock as a signing timestamp: 10 us units since 2015-01-01 00:00 UTC.
pub fn clock_10us() -> u64 {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros());
    (now.saturating_sub(1_420_070_400 * 1_000_000) / 10) as u64
}

/// What a signer remembers: its own last timestamp and the last one
/// accepted from each (link id, system, component) stream.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SignerState {
    /// The last timestamp we signed with.
    pub own: u64,
    /// Last accepted timestamp per (link id, system, component).
    pub streams: BTreeMap<(u8, u32, u8), u64>,
}

/// Largest signing state file read, bytes.
const MAX_STATE_BYTES: u64 = 1024 * 1024;

impl SignerState {
    /// The state file's text: a header line, `own T`, and one
    /// `stream LINK SYSTEM COMPONENT T` line per stream.
    pub(crate) fn to_text(&self) -> String {
        let mut s = format!("# dhole signing state 1\nown {}\n", self.own);
        for ((l, sys, c), t) in &self.streams {
            s.push_str(&format!("stream {l} {sys} {c} {t}\n"));
        }
        s
    }

    /// Parse [`SignerState::to_text`]'s output; `path` is for messages.
    /// Every timestamp must fit MAVLink's 48 bits and be no more than
    /// [`MAX_AHEAD_10US`] ahead of our clock: a state from the future
    /// would make every honest frame look like a replay.
    pub(crate) fn from_text(path: &Path, text: &str) -> Result<SignerState, SigningError> {
        SignerState::from_text_at(path, text, clock_10us())
    }

    /// [`SignerState::from_text`] with our clock reading `now` (10 us
    /// units since 2015-01-01).
    pub(crate) fn from_text_at(
        path: &Path,
        text: &str,
        now: u64,
    ) -> Result<SignerState, SigningError> {
        let bad = |line: usize, reason: &str| SigningError::State {
            path: path.to_path_buf(),
            reason: format!("line {line}: {reason}"),
        };
        let mut st = SignerState::default();
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
        match lines.next() {
            Some((_, "# dhole signing state 1")) => {}
            _ => return Err(bad(1, "expected the header \"# dhole signing state 1\"")),
        }
        for (n, line) in lines {
            let f: Vec<&str> = line.split_whitespace().collect();
            let num = |s: &str| {
                s.parse::<u64>()
                    .map_err(|_| bad(n, "expected a whole number"))
            };
            let stamp = |s: &str| {
                let t = num(s)?;
                if t >= MAX_TIMESTAMP {
                    return Err(bad(n, "timestamp does not fit MAVLink's 48 bits"));
                }
                if t > now.saturating_add(MAX_AHEAD_10US) {
                    return Err(bad(
                        n,
                        &format!(
                            "timestamp {t} is {:.1} s ahead of this clock ({now}); at most {} s are allowed",
                            (t - now) as f64 / 100_000.0,
                            MAX_AHEAD_10US / 100_000
                        ),
                    ));
                }
                Ok(t)
            };
            match f.as_slice() {
                [] => {}
                ["own", t] => st.own = stamp(t)?,
                ["stream", l, sys, c, t] => {
                    let l = u8::try_from(num(l)?).map_err(|_| bad(n, "link id above 255"))?;
                    let sys = u32::try_from(num(sys)?).map_err(|_| bad(n, "system id too big"))?;
                    let c = u8::try_from(num(c)?).map_err(|_| bad(n, "component above 255"))?;
                    st.streams.insert((l, sys, c), stamp(t)?);
                }
                _ => {
                    return Err(bad(
                        n,
                        "expected `own T` or `stream LINK SYSTEM COMPONENT T`",
                    ))
                }
            }
        }
        Ok(st)
    }

    /// Read a state file; a missing file is a fresh state.
    pub fn load(path: &Path) -> Result<SignerState, SigningError> {
        use std::io::Read;
        let err = |reason: String| SigningError::State {
            path: path.to_path_buf(),
            reason,
        };
        let file = match crate::util::input::open_regular_file(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(SignerState::default()),
            Err(e) => return Err(err(format!("cannot read: {e}"))),
            Ok(f) => f,
        };
        let mut text = String::new();
        file.take(MAX_STATE_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(|e| err(format!("cannot read: {e}")))?;
        if text.len() as u64 > MAX_STATE_BYTES {
            return Err(err(format!("larger than {MAX_STATE_BYTES} bytes")));
        }
        SignerState::from_text(path, &text)
    }

    /// Write the state file atomically.
    pub fn save(&self, path: &Path) -> Result<(), SigningError> {
        crate::util::atomic_write::write_atomic(path, self.to_text().as_bytes()).map_err(|e| {
            SigningError::State {
                path: path.to_path_buf(),
                reason: e.to_string(),
            }
        })
    }
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not signed, and unsigned frames are not accepted.
    Unsigned,
    /// Signed with another key (or corrupted).
    BadSignature,
    /// Not newer than the last frame of its stream.
    Replay,
    /// The first frame of a stream, over a minute behind our clock.
    TooOld,
    /// More than [`MAX_AHEAD_10US`] ahead of our clock.
    Future,
}

struct Inner {
    state: SignerState,
    /// Changed since the last [`Signer::take_changed`].
    changed: bool,
}

/// Signs what we send and checks what we receive on one link (see the
/// module docs for the rules).
pub struct Signer {
    key: [u8; 32],
    link_id: u8,
    allow_unsigned: bool,
    inner: Mutex<Inner>,
}

impl Signer {
    /// A signer for `key` on `link_id`, starting from `state` (a persisted
    /// one, or the default). `allow_unsigned` lets unsigned frames through
    /// (frames signed wrongly or replayed are dropped all the same).
    pub fn new(
        key: &SigningKey,
        link_id: u8,
        allow_unsigned: bool,
        mut state: SignerState,
    ) -> Self {
        for t in state.streams.values_mut() {
            *t = t.saturating_add(RESTORE_MARGIN_10US);
        }
        if !state.streams.is_empty() || state.own > 0 {
            state.own = state.own.saturating_add(RESTORE_MARGIN_10US);
        }
        Signer {
            key: key.0,
            link_id,
            allow_unsigned,
            inner: Mutex::new(Inner {
                state,
                changed: false,
            }),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Accept or refuse one received frame. A refused frame changes nothing.
    pub fn check(&self, raw: &MAVLinkMessageRaw) -> Result<(), Refusal> {
        let m = match raw {
            MAVLinkMessageRaw::V1(_) => {
                return if self.allow_unsigned {
                    Ok(())
                } else {
                    Err(Refusal::Unsigned)
                }
            }
            MAVLinkMessageRaw::V2(m) => m,
        };
        if m.incompatibility_flags() & mavlink::consts::v2::IFLAG_SIGNED == 0 {
            return if self.allow_unsigned {
                Ok(())
            } else {
                Err(Refusal::Unsigned)
            };
        }
        let ts = m.signature_timestamp();
        let mut inner = self.lock();
        let clock = clock_10us().max(inner.state.own);
        if ts > clock.saturating_add(MAX_AHEAD_10US) {
            return Err(Refusal::Future);
        }
        let stream = (m.signature_link_id(), m.system_id(), m.component_id());
        match inner.state.streams.get(&stream) {
            Some(&last) if ts <= last => return Err(Refusal::Replay),
            Some(_) => {}
            None => {
                let newest = inner
                    .state
                    .streams
                    .values()
                    .copied()
                    .max()
                    .unwrap_or(0)
                    .max(clock);
                if ts.saturating_add(NEW_STREAM_BEHIND_10US) < newest {
                    return Err(Refusal::TooOld);
                }
            }
        }
        let mut sig = [0u8; 6];
        m.calculate_signature(&self.key, &mut sig);
        if sig != m.signature_value() {
            return Err(Refusal::BadSignature);
        }
        inner.state.streams.insert(stream, ts);
        inner.changed = true;
        Ok(())
    }

    /// `msg` as one signed MAVLink 2 frame from `header`.
    pub fn sign<M: Message>(&self, header: MavHeader, msg: &M) -> MAVLinkV2MessageRaw {
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message_for_signing(header, msg);
        let ts = {
            let mut inner = self.lock();
            let ts = clock_10us().max(inner.state.own.saturating_add(1));
            inner.state.own = ts;
            inner.changed = true;
            ts
        };
        raw.signature_timestamp_bytes_mut()
            .copy_from_slice(&ts.to_le_bytes()[..6]);
        *raw.signature_link_id_mut() = self.link_id;
        let mut sig = [0u8; 6];
        raw.calculate_signature(&self.key, &mut sig);
        raw.signature_value_mut().copy_from_slice(&sig);
        raw
    }

    /// The state now, if it changed since the last call (for persisting).
    pub(crate) fn take_changed(&self) -> Option<SignerState> {
        let mut inner = self.lock();
        if inner.changed {
            inner.changed = false;
            Some(inner.state.clone())
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_timestamps_are_48_bit_and_not_from_the_future() {
        let p = Path::new("s");
        let now = 300_000_000_000u64;
        let text = |body: String| format!("# dhole signing state 1\n{body}");
        let ok = SignerState::from_text_at(
            p,
            &text(format!(
                "own {now}\nstream 0 255 190 {}\n",
                now + MAX_AHEAD_10US
            )),
            now,
        )
        .unwrap();
        assert_eq!(ok.own, now);
        for (body, line, why) in [
            (format!("own {}\n", 1u64 << 48), 2, "48 bits"),
            (format!("own {}\n", u64::MAX), 2, "48 bits"),
            (
                format!("own {}\n", now + MAX_AHEAD_10US + 1),
                2,
                "ahead of this clock",
            ),
            (
                format!("own 5\nstream 0 255 190 {}\n", now + 100 * MAX_AHEAD_10US),
                3,
                "ahead of this clock",
            ),
        ] {
            let e = SignerState::from_text_at(p, &text(body.clone()), now)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("line {line}: ")) && e.contains(why),
                "{body}: {e}"
            );
        }
    }

    #[test]
    fn reads_raw_and_hex_keys() {
        let p = Path::new("k");
        let raw: Vec<u8> = (0u8..32).collect();
        assert_eq!(SigningKey::from_bytes(p, &raw).unwrap().0.to_vec(), raw);
        let hex: String = raw.iter().map(|b| format!("{b:02X}")).collect::<String>() + "\n";
        assert_eq!(
            SigningKey::from_bytes(p, hex.as_bytes())
                .unwrap()
                .0
                .to_vec(),
            raw
        );
    }

    #[test]
    fn refuses_short_and_non_hex_keys() {
        let p = Path::new("k");
        let e = SigningKey::from_bytes(p, b"abc").unwrap_err().to_string();
        assert!(e.contains("32 raw bytes or 64 hexadecimal"), "{e}");
        let bad = "g".repeat(64);
        let e = SigningKey::from_bytes(p, bad.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not hexadecimal at character 1"), "{e}");
    }
}
