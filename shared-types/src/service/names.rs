//! Service names, run-id limits and the topic of each message type.

use super::*;

/// Publish-subscribe service of [`StateSample`] (plant → guidance, monitor).
pub const STATE: &str = "state";
/// Publish-subscribe service of [`GuidanceCommand`] (guidance → plant, monitor).
pub const COMMAND: &str = "command";
/// Publish-subscribe service of [`TickReport`] (plant → monitor).
pub const TICK_REPORT: &str = "tick_report";
/// Publish-subscribe service of [`CycleReport`] (guidance → monitor).
pub const CYCLE_REPORT: &str = "cycle_report";
/// Event service the plant notifies right after publishing a [`StateSample`]; the guidance
/// (and optionally the monitor) wait on it instead of polling.
pub const STATE_EVENT: &str = "state_event";
/// Event service the guidance notifies right after publishing a [`GuidanceCommand`].
pub const COMMAND_EVENT: &str = "command_event";

/// Prefix of every run's iceoryx2 global prefix: `pmpc_<run id>_`.
pub const PREFIX_BASE: &str = "pmpc_";

/// Maximum length of a run id.
pub const RUN_ID_MAX_LEN: usize = 32;

/// Human-readable form of a valid run id, used in error messages.
pub const RUN_ID_FORM: &str =
    "1 to 32 characters of [a-z0-9-] starting with a lowercase letter or a digit";

/// Directory of POSIX shared memory objects on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// A message type with its one publish-subscribe service.
pub trait Topic: Debug + ZeroCopySend + Copy + 'static {
    /// The service name the type is published on.
    const SERVICE: &'static str;
}

impl Topic for StateSample {
    const SERVICE: &'static str = STATE;
}
impl Topic for GuidanceCommand {
    const SERVICE: &'static str = COMMAND;
}
impl Topic for TickReport {
    const SERVICE: &'static str = TICK_REPORT;
}
impl Topic for CycleReport {
    const SERVICE: &'static str = CYCLE_REPORT;
}
