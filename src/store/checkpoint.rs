//! Checkpoint bytes: a sample's resumable state ([`SampleProgress`],
//! which `experiment::progress` defines) as stored in `checkpoints.state`.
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

use serde::{Deserialize, Serialize};

use crate::experiment::{SampleParams, SampleProgress};

/// First bytes of every checkpoint.
pub const CHECKPOINT_MAGIC: &[u8; 8] = b"RIBBONCK";

/// Version of the checkpoint layout. Bump it whenever [`SampleProgress`] or
/// anything inside it changes shape: older checkpoints are then refused
/// (the job restarts from zero) instead of misread.
pub const CHECKPOINT_FORMAT: u32 = 3;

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
struct EnvelopeRef<'a> {
    ribbon: &'a str,
    params_json: String,
    progress: &'a SampleProgress,
}

#[derive(Deserialize)]
struct Envelope {
    ribbon: String,
    params_json: String,
    progress: SampleProgress,
}

fn params_value(p: &SampleParams) -> serde_json::Value {
    serde_json::to_value(p).unwrap_or(serde_json::Value::Null)
}

/// The checkpoint bytes of this progress for the job with parameters `p`.
pub fn encode(progress: &SampleProgress, p: &SampleParams) -> Vec<u8> {
    let envelope = EnvelopeRef {
        ribbon: env!("CARGO_PKG_VERSION"),
        params_json: params_value(p).to_string(),
        progress,
    };
    let mut out = Vec::with_capacity(64 + 8 * progress.vector_values());
    out.extend_from_slice(CHECKPOINT_MAGIC);
    out.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
    // Serialising plain data into a Vec cannot fail.
    out.extend(postcard::to_stdvec(&envelope).expect("postcard encodes plain data"));
    out
}

/// Decode checkpoint bytes written by [`encode`] for the
/// job with parameters `p`; refuse those of another format, another
/// `ribbon` version or another job.
pub fn decode(bytes: &[u8], p: &SampleParams) -> Result<SampleProgress, CheckpointError> {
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
    let envelope: Envelope =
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
