//! Reading a mission file: bytes to text to [`MissionConfig`], then
//! validated, with every failure a [`ConfigError`] naming the file, the key
//! (as a dotted path) and the reason, and the line and column when known.
//!
//! Nothing is read past [`MAX_FILE_BYTES`]; a file is either loaded whole
//! and valid or refused.

use super::MissionConfig;
use std::path::{Path, PathBuf};

/// A mission file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read at all.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The mission file.
        file: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or a key is unknown or has the wrong type.
    #[error("{file}: {location}{reason}")]
    Parse {
        /// The mission file.
        file: PathBuf,
        /// `line L, column C: key `k`: `, each part when known.
        location: String,
        /// Dotted key path (`planner.population`), empty for the top level.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The values parse but make no sense together.
    #[error("{file}: key `{key}`: {reason}")]
    Invalid {
        /// The mission file.
        file: PathBuf,
        /// Dotted key path.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// Largest mission file read, bytes. A real one is a few kilobytes;
/// anything bigger is refused before it is read into memory.
pub(crate) const MAX_FILE_BYTES: u64 = 1024 * 1024;

/// Read and validate a mission file. A leading UTF-8 byte-order mark (as
/// Windows Notepad writes) is dropped; text that is not UTF-8 is refused
/// with the line and column of the first bad byte.
pub fn load(path: &Path) -> Result<MissionConfig, ConfigError> {
    use std::io::Read;
    let io = |source| ConfigError::Io {
        file: path.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    crate::util::input::open_regular_file(path)
        .map_err(io)?
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {MAX_FILE_BYTES} bytes, not a mission file"),
        )));
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        // The valid prefix is text, so the position can be counted in it.
        let valid = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or("");
        let (line, col) = line_col(valid, valid.len());
        ConfigError::Parse {
            file: path.to_path_buf(),
            location: format!("line {line}, column {col}: "),
            key: String::new(),
            reason: "not UTF-8 text (save the file as UTF-8)".to_string(),
        }
    })?;
    parse(text, path)
}

/// Parse and validate mission-file text; `file` is used in messages only.
pub fn parse(text: &str, file: &Path) -> Result<MissionConfig, ConfigError> {
    check_shapes(text, file)?;
    let de = toml::Deserializer::new(text);
    let mut cfg: MissionConfig = serde_path_to_error::deserialize(de).map_err(|e| {
        let key = match e.path().to_string() {
            k if k == "." => String::new(),
            k => k,
        };
        let inner = e.into_inner();
        let mut location = inner
            .span()
            .map(|s| {
                let (line, col) = line_col(text, s.start);
                format!("line {line}, column {col}: ")
            })
            .unwrap_or_default();
        if !key.is_empty() {
            location.push_str(&format!("key `{key}`: "));
        }
        ConfigError::Parse {
            file: file.to_path_buf(),
            location,
            key,
            reason: inner.message().trim().to_string(),
        }
    })?;
    super::geo::resolve_mission(&mut cfg, file)?;
    cfg.validate(file)?;
    Ok(cfg)
}

/// Fixed-length arrays of the mission file, with their lengths: serde
/// would read the first N values of a longer array and drop the rest.
const ARRAY_KEYS: [(&str, usize); 7] = [
    ("start", 3),
    ("goal", 3),
    ("planner.weights", 3),
    ("terrain.peak_height", 2),
    ("terrain.peak_radius", 2),
    ("terrain.hill_height", 2),
    ("terrain.hill_sigma", 2),
];

/// Sections that must be tables: serde would read `home = [lat, lon, alt]`
/// as a struct by position, which is not a documented form.
const TABLE_KEYS: [&str; 5] = ["home", "map", "terrain", "planner", "vehicle"];

/// Refuse arrays of the wrong length and sections written as arrays,
/// before serde reads the file. Syntax errors are left to serde, which
/// gives their line and column.
fn check_shapes(text: &str, file: &Path) -> Result<(), ConfigError> {
    let Ok(doc) = text.parse::<toml::Table>() else {
        return Ok(());
    };
    let bad = |key: &str, reason: String| ConfigError::Invalid {
        file: file.to_path_buf(),
        key: key.to_string(),
        reason,
    };
    let lookup = |key: &str| {
        let mut parts = key.split('.');
        let first = doc.get(parts.next()?)?;
        parts.try_fold(first, |v, k| v.as_table()?.get(k))
    };
    for key in TABLE_KEYS {
        if let Some(v) = doc.get(key) {
            if !v.is_table() {
                return Err(bad(
                    key,
                    format!(
                        "must be a [{key}] section (a table of named keys), found {}",
                        v.type_str()
                    ),
                ));
            }
        }
    }
    for (key, len) in ARRAY_KEYS {
        if let Some(toml::Value::Array(a)) = lookup(key) {
            if a.len() != len {
                return Err(bad(
                    key,
                    format!("must have exactly {len} values, found {}", a.len()),
                ));
            }
        }
    }
    Ok(())
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
