//! Event ids used on the event services.

use iceoryx2::prelude::EventId;

/// New data was published (the default id of [`open_notifier`](super::open_notifier)).
pub const DATA: EventId = EventId::new(1);
/// A notifier of the service was dropped (its process ended normally).
pub const NOTIFIER_DROPPED: EventId = EventId::new(2);
/// A notifier was found dead (its process crashed) during a dead-node cleanup.
pub const NOTIFIER_DEAD: EventId = EventId::new(3);
