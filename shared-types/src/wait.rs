//! Waiting for a peer's next message: busy-poll (lowest latency, burns a core) or event
//! wake-up (an iceoryx2 event service the publisher notifies after each send).

use std::time::Duration;

use crate::clock::now_ns;
use crate::service::{Listener, ServiceError, wait_event};

/// How a receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeMode {
    /// Spin on the subscriber.
    Busy,
    /// Block on the event listener.
    Event,
}

impl std::str::FromStr for WakeMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "busy" => Ok(WakeMode::Busy),
            "event" => Ok(WakeMode::Event),
            _ => Err(format!("--wake must be busy or event, got {s:?}")),
        }
    }
}

/// Waits until `ready()` returns `Some`, or `timeout_ns` passes (then `Ok(None)`).
/// In event mode the listener is waited on in slices of at most 1 ms, so a lost
/// notification costs at most that.
pub fn wait_until<T, E: From<ServiceError>>(
    mode: WakeMode,
    listener: Option<&Listener>,
    timeout_ns: u64,
    mut ready: impl FnMut() -> Result<Option<T>, E>,
) -> Result<Option<T>, E> {
    let start = now_ns();
    loop {
        if let Some(v) = ready()? {
            return Ok(Some(v));
        }
        let elapsed = now_ns().saturating_sub(start);
        if elapsed >= timeout_ns {
            return Ok(None);
        }
        match (mode, listener) {
            (WakeMode::Event, Some(l)) => {
                let left = Duration::from_nanos((timeout_ns - elapsed).min(1_000_000));
                wait_event(l, Some(left))?;
            }
            _ => {
                for _ in 0..64 {
                    std::hint::spin_loop();
                }
            }
        }
    }
}
