//! Run ids: their form, validation and the iceoryx2 prefix of a run.

use super::*;

/// A validated run id (see [`validate_run_id`]) with its stable 64-bit hash.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunId {
    id: String,
    hash: u64,
}

impl RunId {
    /// The run id string.
    pub fn as_str(&self) -> &str {
        &self.id
    }

    /// FNV-1a (64 bit) hash of the run id string; the `run_id` field of every message.
    /// Stable across processes, builds and platforms.
    pub fn hash(&self) -> u64 {
        self.hash
    }

    /// The iceoryx2 global prefix of the run: `pmpc_<run id>_`.
    pub fn prefix(&self) -> String {
        format!("{PREFIX_BASE}{}_", self.id)
    }
}

impl core::fmt::Display for RunId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.id)
    }
}

impl core::str::FromStr for RunId {
    type Err = RunIdError;
    fn from_str(s: &str) -> Result<Self, RunIdError> {
        validate_run_id(s)
    }
}

impl AsRef<str> for RunId {
    fn as_ref(&self) -> &str {
        &self.id
    }
}

/// 64-bit FNV-1a hash of `bytes`.
pub const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        hash ^= bytes[i] as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    hash
}

/// Validates a run id: 1 to [`RUN_ID_MAX_LEN`] characters of `[a-z0-9-]`, starting with a
/// lowercase letter or a digit.
pub fn validate_run_id(s: &str) -> Result<RunId, RunIdError> {
    let fail = |problem| {
        Err(RunIdError {
            given: s.to_owned(),
            problem,
        })
    };
    let Some(first) = s.bytes().next() else {
        return fail("it is empty");
    };
    if s.len() > RUN_ID_MAX_LEN {
        return fail("it is longer than 32 characters");
    }
    if !s
        .bytes()
        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
    {
        return fail("it contains a character outside [a-z0-9-]");
    }
    if first == b'-' {
        return fail("it starts with '-'");
    }
    Ok(RunId {
        id: s.to_owned(),
        hash: fnv1a64(s.as_bytes()),
    })
}
