//! What the reading and the writing of MCAP files share: the messages and channels as
//! read, the errors, and the length checks of record bodies (MCAP specification).

use std::collections::BTreeMap;
use std::path::PathBuf;

/// A recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// The channel's topic name.
    pub topic: String,
    /// `pkg/msg/Type` of the channel's schema ("" if none).
    pub schema_name: String,
    /// MCAP log time (when the message was recorded), ns since the epoch.
    pub log_time: u64,
    /// MCAP publish time (the message's stamp as the node records it), ns since the epoch.
    pub publish_time: u64,
    /// CDR payload with its encapsulation header.
    pub data: Vec<u8>,
}

/// A bag that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file or directory could not be opened, listed or read (or is a directory
    /// without `.mcap` files).
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP file (no MCAP magic at the start)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file is cut short or corrupt: the damage a strict read stops at, or record
    /// lengths the MCAP reader gave up on (then `messages` is 0).
    #[error("{path}: truncated or corrupt after {messages} readable messages: {detail}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Messages read before the damage.
        messages: usize,
        /// What is wrong, and where in the file.
        detail: String,
    },
    /// Writing failed (the mcap writer's error with its causes, or an unknown topic).
    #[error("{path}: {detail}")]
    Write {
        /// The file being written.
        path: PathBuf,
        /// The error and its causes ([`crate::bag::error_chain`]).
        detail: String,
    },
    /// The file could not be created (or already exists, for [`crate::bag::BagWriter::create_new`]).
    #[error("{path}: cannot create: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Channels and schemas of a bag, by topic.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Channels {
    /// topic → (schema name, schema text, message encoding, metadata)
    pub by_topic: BTreeMap<String, (String, String, String, BTreeMap<String, String>)>,
}

/// A field of a record body, for the length checks of [`fields_fit`].
#[derive(Clone, Copy)]
pub(crate) enum Field {
    Fixed(usize),
    /// u32 length + bytes (strings and u32-prefixed byte arrays).
    Prefixed,
    /// u32 byte length + (string, string) entries.
    StrMap,
    /// u32 byte length + fixed-size entries.
    Opaque,
}

/// Leading fields of the top-level records that carry lengths (MCAP spec).
pub(crate) fn layout(op: u8) -> &'static [Field] {
    use Field::*;
    match op {
        0x01 => &[Prefixed, Prefixed],                     // Header
        0x03 => &[Fixed(2), Prefixed, Prefixed, Prefixed], // Schema
        0x04 => &[Fixed(4), Prefixed, Prefixed, StrMap],   // Channel
        0x06 => &[Fixed(28), Prefixed],                    // Chunk
        0x07 => &[Fixed(2), Opaque],                       // MessageIndex
        0x08 => &[Fixed(32), Opaque, Fixed(8), Prefixed],  // ChunkIndex
        0x0B => &[Fixed(42), Opaque],                      // Statistics
        0x09 => &[Fixed(16), Prefixed, Prefixed],          // Attachment
        0x0A => &[Fixed(40), Prefixed, Prefixed],          // AttachmentIndex
        0x0C => &[Prefixed, StrMap],                       // Metadata
        0x0D => &[Fixed(16), Prefixed],                    // MetadataIndex
        _ => &[],
    }
}

fn u32_at(b: &[u8], i: usize) -> Option<usize> {
    b.get(i..i + 4).map(|x| u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as usize)
}

/// True when every length in `fields` fits inside `body`.
pub(crate) fn fields_fit(body: &[u8], fields: &[Field]) -> bool {
    let mut at = 0usize;
    for f in fields {
        match f {
            Field::Fixed(n) => at += n,
            Field::Prefixed => match u32_at(body, at) {
                Some(n) if at + 4 + n <= body.len() => at += 4 + n,
                _ => return false,
            },
            Field::Opaque => match u32_at(body, at) {
                Some(n) if at + 4 + n <= body.len() => at += 4 + n,
                _ => return false,
            },
            Field::StrMap => {
                let Some(n) = u32_at(body, at) else { return false };
                let end = at + 4 + n;
                if end > body.len() {
                    return false;
                }
                let mut p = at + 4;
                while p < end {
                    for _ in 0..2 {
                        match u32_at(body, p) {
                            Some(k) if p + 4 + k <= end => p += 4 + k,
                            _ => return false,
                        }
                    }
                }
                at = end;
            }
        }
        if at > body.len() {
            return false;
        }
    }
    true
}
