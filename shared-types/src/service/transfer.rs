//! Sending, receiving and waiting: the operations on open ports.

use super::*;

/// Sends `value` (zero-copy loan, write, send). Returns the number of subscribers reached.
pub fn publish<T: Debug + ZeroCopySend + 'static>(
    publisher: &Publisher<T>,
    value: T,
) -> Result<usize, TransferError> {
    let sample = publisher.loan_uninit().map_err(TransferError::Loan)?;
    sample
        .write_payload(value)
        .send()
        .map_err(TransferError::Send)
}

/// A publisher that loans its next sample ahead of time ([`Preloaned::preload`], called
/// while the process has nothing better to do), so that [`Preloaned::publish`] only writes
/// and sends. Measured in real-time flights (guidance, after its compute): loan + write +
/// send 13.2 us p50 (9.5 + 0.3 + 3.4) before, write + send of the preloaded sample 9.9 us:
/// the first touch of iceoryx2's shared memory after the compute pays the cache and TLB
/// misses whichever call it is, and preloading takes the rest of the loan off the leg.
pub struct Preloaned<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<T>,
    next: std::cell::RefCell<Option<SampleUninit<T>>>,
}

/// A loaned, not yet written sample of a [`Publisher<T>`].
pub type SampleUninit<T> =
    iceoryx2::sample_mut_uninit::SampleMutUninit<ipc::Service, core::mem::MaybeUninit<T>, ()>;

impl<T: Debug + ZeroCopySend + 'static> Preloaned<T> {
    /// Wraps `publisher`; nothing is loaned yet.
    pub fn new(publisher: Publisher<T>) -> Self {
        Preloaned {
            publisher,
            next: std::cell::RefCell::new(None),
        }
    }

    /// Loans the next sample now, unless one is loaned already.
    pub fn preload(&self) -> Result<(), TransferError> {
        let mut next = self.next.borrow_mut();
        if next.is_none() {
            *next = Some(self.publisher.loan_uninit().map_err(TransferError::Loan)?);
        }
        Ok(())
    }

    /// Publishes `value` in the preloaded sample (loaning one now if none is), as
    /// [`publish`]; the next sample is not loaned (call [`Preloaned::preload`] for that).
    pub fn publish(&self, value: T) -> Result<usize, TransferError> {
        let loaned = self.next.borrow_mut().take();
        let sample = match loaned {
            Some(s) => s,
            None => self.publisher.loan_uninit().map_err(TransferError::Loan)?,
        };
        sample
            .write_payload(value)
            .send()
            .map_err(TransferError::Send)
    }
}

/// Drains the subscriber's queue and returns the newest message with the number of
/// messages drained (including the returned one), or `None` if the queue was empty.
pub fn receive_latest<T: Debug + ZeroCopySend + Copy + 'static>(
    subscriber: &Subscriber<T>,
) -> Result<Option<(T, usize)>, TransferError> {
    let mut latest = None;
    let mut count = 0;
    while let Some(sample) = subscriber.receive().map_err(TransferError::Receive)? {
        latest = Some(*sample.payload());
        count += 1;
    }
    Ok(latest.map(|v| (v, count)))
}

/// Notifications collected by [`wait_event`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wake {
    /// Number of [`event_id::DATA`] notifications.
    pub data: u64,
    /// A notifier was dropped.
    pub notifier_dropped: bool,
    /// A notifier was found dead.
    pub notifier_dead: bool,
    /// Notifications with other ids.
    pub other: u64,
}

impl Wake {
    /// Whether nothing was received (timeout).
    pub fn is_empty(&self) -> bool {
        *self == Wake::default()
    }
}

/// Waits for notifications: returns at once with whatever is pending if `timeout` is zero,
/// otherwise blocks until at least one notification arrives or `timeout` passes (`None` =
/// forever). iceoryx2 0.10 listeners collect all pending notifications per call (there is no
/// `*_wait_one`); they are summarised in a [`Wake`].
pub fn wait_event(listener: &Listener, timeout: Option<Duration>) -> Result<Wake, TransferError> {
    let mut wake = Wake::default();
    let collect = |activation: EventActivation| {
        if activation.id == event_id::DATA {
            wake.data += activation.count;
        } else if activation.id == event_id::NOTIFIER_DROPPED {
            wake.notifier_dropped = true;
        } else if activation.id == event_id::NOTIFIER_DEAD {
            wake.notifier_dead = true;
        } else {
            wake.other += activation.count;
        }
    };
    match timeout {
        Some(Duration::ZERO) => listener.try_wait(collect),
        Some(t) => listener.timed_wait(collect, t),
        None => listener.blocking_wait(collect),
    }
    .map_err(TransferError::Wait)?;
    Ok(wake)
}
