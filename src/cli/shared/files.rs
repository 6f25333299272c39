//! Result files of the experiment commands.

use crate::cli::CliError;
use dhole::output::write_atomic;
use std::path::Path;

/// Write a file atomically; a failure names the path.
pub(crate) fn write(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic(path, bytes).map_err(CliError::bad_input)
}
/// Pretty JSON; serialising our own structs fails only on a bug, which is
/// still reported rather than unwrapped.
pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> Result<Vec<u8>, CliError> {
    serde_json::to_vec_pretty(v).map_err(|e| CliError::failed(anyhow::Error::new(e)))
}
