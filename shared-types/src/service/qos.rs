//! The fixed quality-of-service settings of all services of the project.

use core::time::Duration;

/// Publishers per publish-subscribe service: the regular one plus a restarted guidance
/// that may briefly overlap its predecessor.
pub const MAX_PUBLISHERS: usize = 2;
/// Subscribers per publish-subscribe service: guidance, plant, monitor, plus one spare
/// (a test probe or a restarted process overlapping its predecessor).
pub const MAX_SUBSCRIBERS: usize = 4;
/// Nodes (processes) that may open a service at once: plant, guidance, monitor, a
/// restarted guidance, a launcher/test probe, with headroom for nodes of crashed processes
/// that were not yet cleaned up.
pub const MAX_NODES: usize = 8;
/// No history: a late subscriber starts with the next live message, never a stale one.
pub const HISTORY_SIZE: usize = 0;
/// Subscriber queue depth: 2.56 s of 100 Hz traffic, so the monitor never loses a sample
/// as long as it reads at least every couple of seconds.
pub const SUBSCRIBER_MAX_BUFFER_SIZE: usize = 256;
/// Bytes of queue each subscriber gets per service. A lockstep flight runs faster than the
/// monitor may be scheduled on a loaded 2-core machine, and nothing in lockstep waits for
/// the monitor (its death must not stop the flight): 1 MiB holds a whole nominal flight's
/// states (6553 of them; a flight has ~5300) and tick reports, so the monitor loses none.
pub const SUBSCRIBER_QUEUE_BYTES: usize = 1 << 20;

/// The queue depth for a payload of `size` bytes: [`SUBSCRIBER_QUEUE_BYTES`] worth, at
/// least [`SUBSCRIBER_MAX_BUFFER_SIZE`].
pub const fn buffer_size_for(size: usize) -> usize {
    let n = SUBSCRIBER_QUEUE_BYTES / if size == 0 { 1 } else { size };
    if n < SUBSCRIBER_MAX_BUFFER_SIZE {
        SUBSCRIBER_MAX_BUFFER_SIZE
    } else {
        n
    }
}
/// Samples a subscriber may hold (borrow) at once before returning them.
pub const SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 4;
/// A full subscriber queue drops its oldest sample: a slow subscriber never blocks the
/// publisher (the plant's real-time loop).
pub const ENABLE_SAFE_OVERFLOW: bool = true;

/// Notifiers per event service (same reasoning as [`MAX_PUBLISHERS`]).
pub const MAX_NOTIFIERS: usize = 2;
/// Listeners per event service.
pub const MAX_LISTENERS: usize = 4;
/// Largest event id used (see [`crate::service::event_id`]); small to keep the
/// listener's bit set cheap.
pub const EVENT_ID_MAX_VALUE: usize = 7;

/// How long the dead-node cleanup waits for another process that is cleaning up the same
/// dead node (the three processes of a run start at once).
pub const CLEANUP_TIMEOUT: Duration = Duration::from_millis(500);
