//! Checkpoint bytes: a sample's resumable state (the experiment's
//! `SampleProgress`, opaque here: any `Serialize` value) as stored in
//! `checkpoints.state`, tied to the job it belongs to by the job's
//! parameters (any `Serialize` value, compared as JSON).
//!
//! # Encoding
//!
//! ```text
//! b"RIBBONCK"  magic, 8 bytes
//! u32 LE       CHECKPOINT_FORMAT
//! postcard     Envelope { ribbon version, the job's parameters as JSON, the progress }
//! ```
//!
//! postcard writes every `f64` as its 8 little-endian bytes (vectors as a
//! varint length and the raw values), so NaN bins of a stress profile, and
//! every other value, round-trip exactly; JSON could not. The header lets a
//! reader refuse, before decoding anything, a checkpoint of another format;
//! the envelope lets it refuse one of another `ribbon` version (whose
//! solver may take other steps) or of another job (other parameters).

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// First bytes of every checkpoint.
pub const CHECKPOINT_MAGIC: &[u8; 8] = b"RIBBONCK";

/// Version of the checkpoint layout. Bump it whenever the progress encoded
/// (the experiment's `SampleProgress`) or anything inside it changes shape: older checkpoints are then refused
/// (the job restarts from zero) instead of misread.
pub const CHECKPOINT_FORMAT: u32 = 4;

/// Why a checkpoint cannot be resumed (the job then starts from zero).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CheckpointError {
    /// The bytes do not start with [`CHECKPOINT_MAGIC`].
    #[error("not a ribbon checkpoint")]
    NotACheckpoint,
    /// Another [`CHECKPOINT_FORMAT`].
    #[error("checkpoint format {found}, this ribbon reads format {supported}")]
    Format {
        /// Format in the checkpoint.
        found: u32,
        /// [`CHECKPOINT_FORMAT`].
        supported: u32,
    },
    /// Written by another `ribbon` version.
    #[error("checkpoint written by ribbon {found}, this is ribbon {running}")]
    Version {
        /// Version in the checkpoint.
        found: String,
        /// This binary's version.
        running: String,
    },
    /// The parameters differ from the job's: a checkpoint of another job.
    #[error("checkpoint of another job (its parameters differ)")]
    OtherJob,
    /// The bytes do not decode.
    #[error("checkpoint does not decode: {0}")]
    Corrupt(String),
}

#[derive(Serialize)]
struct EnvelopeRef<'a, T> {
    ribbon: &'a str,
    params_json: String,
    progress: &'a T,
}

#[derive(Deserialize)]
struct Envelope<T> {
    ribbon: String,
    params_json: String,
    progress: T,
}

fn params_value(p: &impl Serialize) -> serde_json::Value {
    serde_json::to_value(p).unwrap_or(serde_json::Value::Null)
}

/// The checkpoint bytes of this progress for the job with parameters `p`.
pub fn encode<T: Serialize>(progress: &T, p: &impl Serialize) -> Vec<u8> {
    let envelope = EnvelopeRef {
        ribbon: env!("CARGO_PKG_VERSION"),
        params_json: params_value(p).to_string(),
        progress,
    };
    // Serialising plain data into a Vec cannot fail.
    let body = postcard::to_stdvec(&envelope).expect("postcard encodes plain data");
    let mut out = Vec::with_capacity(CHECKPOINT_MAGIC.len() + 4 + body.len());
    out.extend_from_slice(CHECKPOINT_MAGIC);
    out.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
    out.extend(body);
    out
}

/// Decode checkpoint bytes written by [`encode`] for the
/// job with parameters `p`; refuse those of another format, another
/// `ribbon` version or another job.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], p: &impl Serialize) -> Result<T, CheckpointError> {
    let rest = bytes
        .strip_prefix(CHECKPOINT_MAGIC.as_slice())
        .ok_or(CheckpointError::NotACheckpoint)?;
    let (format, body) = rest
        .split_first_chunk::<4>()
        .ok_or(CheckpointError::NotACheckpoint)?;
    let found = u32::from_le_bytes(*format);
    if found != CHECKPOINT_FORMAT {
        return Err(CheckpointError::Format {
            found,
            supported: CHECKPOINT_FORMAT,
        });
    }
    let envelope: Envelope<T> =
        postcard::from_bytes(body).map_err(|e| CheckpointError::Corrupt(e.to_string()))?;
    if envelope.ribbon != env!("CARGO_PKG_VERSION") {
        return Err(CheckpointError::Version {
            found: envelope.ribbon,
            running: env!("CARGO_PKG_VERSION").to_string(),
        });
    }
    let theirs: serde_json::Value = serde_json::from_str(&envelope.params_json)
        .map_err(|e| CheckpointError::Corrupt(format!("parameters: {e}")))?;
    if theirs != params_value(p) {
        return Err(CheckpointError::OtherJob);
    }
    Ok(envelope.progress)
}
