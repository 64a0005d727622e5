//! The one place that opens iceoryx2 nodes, services and ports with the project's QoS.
//!
//! Plant, guidance and monitor must open every service with identical settings: iceoryx2
//! treats the settings of an *opener* as minimum requirements and refuses to connect when the
//! existing service offers less (e.g. `DoesNotSupportRequestedMinBufferSize`). Going through
//! the functions here guarantees that the three processes never disagree.
//!
//! # Run isolation
//!
//! Every run has a [`RunId`]. All iceoryx2 resources of a run are created under the iceoryx2
//! *global prefix* `pmpc_<run id>_` (see [`RunId::prefix`]), set in the [`Config`] built by
//! [`run_config`]. iceoryx2 namespaces nodes, services and ports by this prefix, so two runs
//! with different ids never see each other, even when they use the same service names.
//! Run ids cannot contain `_`, so the prefix of one run is never a prefix of another run's
//! prefix (`pmpc_a_` vs `pmpc_a-b_`).
//!
//! The config is built from [`Config::default()`], not from [`Config::global_config()`], so
//! no `iceoryx2.toml` in the working directory, the user's or the system's config directory
//! can make two processes of a run disagree. Its root directory is the user's own
//! ([`iceoryx2_root`]: `/tmp/iceoryx2-<uid>/`, or `$PMPC_ICEORYX2_ROOT`), so two local users
//! never share (or block each other's) iceoryx2 folders. Shared memory names do not depend
//! on the root: a run id that another user's run has is refused
//! ([`ServiceError::RunIdOfAnotherUser`]), and sweeps and cleanups touch this user's files
//! only.
//!
//! One process per node name and run: [`make_node`] refuses a second live `plant`,
//! `guidance` or `monitor` of a run ([`ServiceError::NodeNameTaken`]); a dead one (killed
//! process) does not block its restart.
//!
//! # iceoryx2's log
//!
//! [`run_config`] sets iceoryx2's log level to errors once per process
//! ([`quiet_iceoryx2_log`]; `IOX2_LOG_LEVEL=warn|info|debug|trace` asks for more): iceoryx2
//! logs a crashed peer's expected cleanup as warnings carrying kilobytes of `Debug` output.
//!
//! # Where iceoryx2 keeps the files of a run (Linux, iceoryx2 0.10)
//!
//! With the root `R` ([`iceoryx2_root`], `/tmp/iceoryx2-<uid>/` by default) and the run
//! prefix `P = pmpc_<run id>_`
//! (`<h>` is a 40-hex-digit hash iceoryx2 inserts into every POSIX shared memory name):
//!
//! | what | file |
//! |---|---|
//! | service static config | `R/services/P<service hash>.service` |
//! | service dynamic config (shm) | `/dev/shm/P<h>_<service id>.dynamic` |
//! | publisher data segment (shm) | `/dev/shm/P<h>_<port id>.data` |
//! | publisher → subscriber connection (shm) | `/dev/shm/P<h>_<pub id>_<sub id>.connection` |
//! | listener (unix datagram socket, shm state) | `R/P<listener id>.event`, `/dev/shm/P<h>_<listener id>.event_mgmt` |
//! | node monitor (file lock) | `R/nodes/P<node id>.node_monitor{,_context,_owner_lock}` |
//! | node details, port and service tags | `R/nodes/<node id>/Pnode.details`, `P<port id>.port_tag`, `P<hash>.service_tag` |
//! | node-id counter (persistent shm) | `/dev/shm/P<h>_node.<iceoryx2 version>.global_mgmt` |
//!
//! The directories `R`, `services/` and `nodes/` are shared by all runs of the user and stay.
//! The per-node directory `nodes/<node id>/` carries no prefix; iceoryx2 removes it with the
//! node. Everything else is removed when the last node of the run is dropped, or by the
//! dead-node cleanup after a crash, except the node-id counter: a *persistent* segment that
//! iceoryx2 never removes on its own, one per prefix, i.e. one per run. [`cleanup_run`]
//! removes it once no node of the run is left. [`run_resource_paths`] lists all of the
//! above for leak tests.
//!
//! Limits: node names at most 128 bytes, service names at most 255 bytes, file names and
//! paths at most 255 bytes. The prefix is at most 38 bytes and the longest generated file
//! name (a connection) at most about 170 bytes, so every run id passing [`validate_run_id`]
//! fits. A listener's socket path `R/P<listener id>.event` must fit a unix socket address
//! ([`SOCKET_PATH_MAX`] = 107 bytes; a listener id is up to 39 digits): with a 38-byte prefix
//! the root may have 24 bytes, which `/tmp/iceoryx2-<uid>/` has for every uid below 10^9;
//! [`check_root_setting`] refuses a longer root (or run id) with the numbers.
//!
//! # Dead runs
//!
//! A run whose processes were all killed (SIGKILL, power loss of a container, ...) leaves its
//! files behind, and nobody of that run is left to remove them. [`make_node`] therefore first
//! calls [`sweep_dead_runs`]: every file of [`SHM_DIR`] and of the iceoryx2 root that carries
//! some run's prefix `pmpc_<run id>_` and belongs to this user is grouped by run; a run with no live node whose newest
//! file is at least [`SWEEP_MIN_AGE`] old is removed with [`cleanup_run`]. The age guard keeps
//! the sweep away from a run whose first process is just being created (its node is not
//! listed yet) and from the fresh leftovers a test inspects right after a crash. One process
//! sweeps at a time (a non-blocking `flock` on the iceoryx2 root directory); the others skip.
//! The sweep at start is time-boxed ([`SWEEP_BUDGET`]) so that it never delays a process
//! noticeably; what it leaves is removed by [`sweep_at_exit`], which the processes call when
//! they end.
//!
//! # Permissions
//!
//! iceoryx2 0.10 (without its `dev_permissions` feature) creates every file of a run
//! owner-only: shared memory segments and sockets `0600`, static configs `0400`, its
//! directories `0750`/`0755`. The one exception is the persistent node-id counter
//! (`*.global_mgmt`), which it makes world read-write (`0666`); [`make_node`] sets it to
//! `0600` right after the node is created. [`check_root_dir`] refuses an iceoryx2 root that
//! another user owns or may write to (a second user could otherwise delete or replace the
//! run's files).
//!
//! # Signals
//!
//! The first `node.wait()` (or anything else that asks iceoryx2 whether termination was
//! requested) installs iceoryx2's process-wide signal handler: from then on SIGINT,
//! SIGTERM, SIGQUIT, SIGTSTP, SIGUSR1, SIGCONT, ... are *recorded* instead of acting.
//! A process that calls `node.wait()` once must keep calling it (it returns
//! `Err(NodeWaitFailure::TerminationRequest)` / `Err(NodeWaitFailure::Interrupt)`), or a
//! launcher's `kill -TERM` and Ctrl-C are silently ignored. Creating ports alone does not
//! install it.

use core::fmt::Debug;
use core::time::Duration;
use std::io;
use std::path::{Path as StdPath, PathBuf};

use iceoryx2::node::{NodeCleanupFailure, NodeCreationFailure, NodeListFailure, NodeView as _};
use iceoryx2::port::listener::ListenerCreateError;
pub use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::service_name::ServiceNameError;

use crate::messages::{CycleReport, GuidanceCommand, StateSample, TickReport};

// ---------------------------------------------------------------------------------------------
// Names
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// QoS
// ---------------------------------------------------------------------------------------------

/// The fixed quality-of-service settings of all services of the project.
pub mod qos {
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
}

/// Event ids used on the event services.
pub mod event_id {
    use iceoryx2::prelude::EventId;

    /// New data was published (the default id of [`open_notifier`](super::open_notifier)).
    pub const DATA: EventId = EventId::new(1);
    /// A notifier of the service was dropped (its process ended normally).
    pub const NOTIFIER_DROPPED: EventId = EventId::new(2);
    /// A notifier was found dead (its process crashed) during a dead-node cleanup.
    pub const NOTIFIER_DEAD: EventId = EventId::new(3);
}

/// The publish-subscribe port factory of payload `T`.
pub type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// A publisher of payload `T`.
pub type Publisher<T> = iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>;
/// A subscriber of payload `T`.
pub type Subscriber<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;
/// The event port factory.
pub type Event = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;
/// An event notifier.
pub type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;
/// An event listener.
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;
/// A process's iceoryx2 node (from [`make_node`]).
pub type IpcNode = Node<ipc::Service>;
/// The iceoryx2 config of a run (see [`run_config`]).
pub type RunConfig = iceoryx2::config::Config;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// Failures of this module, with the run and service they concern.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The run id is malformed.
    #[error("invalid run id {given:?}: {problem}; a run id is {RUN_ID_FORM}")]
    InvalidRunId {
        /// The rejected string.
        given: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The node name is not a valid iceoryx2 node name (at most 128 bytes).
    #[error("run {run}: invalid node name {name:?}")]
    InvalidNodeName {
        /// The run id.
        run: String,
        /// The rejected name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: SemanticStringError,
    },
    /// The service name is not a valid iceoryx2 service name.
    #[error("run {run}: invalid service name {service:?}")]
    InvalidServiceName {
        /// The run id.
        run: String,
        /// The rejected name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: ServiceNameError,
    },
    /// The nodes of the run could not be listed.
    #[error("run {run}: cannot list the iceoryx2 nodes")]
    ListNodes {
        /// The run id.
        run: String,
        /// iceoryx2's reason.
        #[source]
        source: NodeListFailure,
    },
    /// Stale resources of dead nodes could not be removed.
    #[error("run {run}: cannot remove the stale resources of {failed} dead node(s)")]
    DeadNodeCleanup {
        /// The run id.
        run: String,
        /// How many dead nodes could not be cleaned up.
        failed: usize,
        /// iceoryx2's reason for the first failure.
        #[source]
        source: NodeCleanupFailure,
    },
    /// The node could not be created.
    #[error("run {run}: cannot create node {name:?}")]
    CreateNode {
        /// The run id.
        run: String,
        /// The node name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: NodeCreationFailure,
    },
    /// A publish-subscribe service could not be opened or created (e.g. another process of
    /// the run uses a different message layout or QoS).
    #[error("run {run}: cannot open publish-subscribe service {service:?}")]
    OpenPubSub {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// An event service could not be opened or created.
    #[error("run {run}: cannot open event service {service:?}")]
    OpenEvent {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// A publisher could not be created (e.g. `max_publishers` exceeded).
    #[error("run {run}: cannot create a publisher on {service:?}")]
    CreatePublisher {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: PublisherCreateError,
    },
    /// A subscriber could not be created (e.g. `max_subscribers` exceeded).
    #[error("run {run}: cannot create a subscriber on {service:?}")]
    CreateSubscriber {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: SubscriberCreateError,
    },
    /// A notifier could not be created.
    #[error("run {run}: cannot create a notifier on {service:?}")]
    CreateNotifier {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: NotifierCreateError,
    },
    /// A listener could not be created.
    #[error("run {run}: cannot create a listener on {service:?}")]
    CreateListener {
        /// The run id.
        run: String,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: ListenerCreateError,
    },
    /// No sample could be loaned from the publisher's data segment.
    #[error("cannot loan a sample")]
    Loan(#[source] LoanError),
    /// A sample could not be delivered.
    #[error("cannot send a sample")]
    Send(#[source] SendError),
    /// A sample could not be received.
    #[error("cannot receive a sample")]
    Receive(#[source] ReceiveError),
    /// A notification could not be sent.
    #[error("cannot notify listeners")]
    Notify(#[source] NotifierNotifyError),
    /// Waiting for a notification failed (e.g. interrupted by a signal).
    #[error("cannot wait for a notification")]
    Wait(#[source] ListenerWaitError),
    /// The iceoryx2 root directory is not safe to use: another user owns it or may write
    /// to it.
    #[error(
        "iceoryx2 root {path}: {problem}; remove it or fix its owner and mode (0755 or stricter, owned by you or root)"
    )]
    UnsafeRoot {
        /// The directory.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// A live node of the same name already belongs to the run: a second plant, guidance or
    /// monitor of one run would interleave its messages with the first one's.
    #[error(
        "--run-id: run {run} already has a live {name} (pid {}); stop it or pick another run id",
        pid_list(pids)
    )]
    NodeNameTaken {
        /// The run id.
        run: String,
        /// The node name.
        name: String,
        /// The process ids of the live nodes of that name (empty if iceoryx2 could not tell).
        pids: Vec<u32>,
    },
    /// Another user has files of a run with this id in [`SHM_DIR`]: the shared memory names
    /// of a run do not depend on the iceoryx2 root, so the two runs would collide.
    #[error(
        "--run-id: run {run} is in use by another user (uid {uid} owns its files in {SHM_DIR}); pick another run id"
    )]
    RunIdOfAnotherUser {
        /// The run id.
        run: String,
        /// The owner of the foreign files.
        uid: u32,
    },
    /// The iceoryx2 root (from [`ROOT_ENV`] or the default) cannot be used for this run.
    #[error("{ROOT_ENV}: iceoryx2 root {path:?}: {problem}")]
    InvalidRoot {
        /// The root as given.
        path: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A leftover file of the run could not be removed.
    #[error("run {run}: cannot remove leftover {path}")]
    RemoveFile {
        /// The run id.
        run: String,
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
}

impl ServiceError {
    /// Whether this is a refusal to start caused by the user's input (run id, environment),
    /// not a fault: the binaries report it as bad input (one line, exit status 2).
    pub fn is_start_refusal(&self) -> bool {
        matches!(
            self,
            ServiceError::NodeNameTaken { .. }
                | ServiceError::RunIdOfAnotherUser { .. }
                | ServiceError::InvalidRoot { .. }
        )
    }
}

fn pid_list(pids: &[u32]) -> String {
    if pids.is_empty() {
        return "unknown".to_owned();
    }
    pids.iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

// ---------------------------------------------------------------------------------------------
// Run id
// ---------------------------------------------------------------------------------------------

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
    type Err = ServiceError;
    fn from_str(s: &str) -> Result<Self, ServiceError> {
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
pub fn validate_run_id(s: &str) -> Result<RunId, ServiceError> {
    let fail = |problem| {
        Err(ServiceError::InvalidRunId {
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

// ---------------------------------------------------------------------------------------------
// Config, nodes, cleanup
// ---------------------------------------------------------------------------------------------

/// Environment variable that overrides the iceoryx2 root directory (see [`iceoryx2_root`]).
pub const ROOT_ENV: &str = "PMPC_ICEORYX2_ROOT";

/// iceoryx2's own environment variable for its log level; the project's default is
/// [`LogLevel::Error`] (see [`quiet_iceoryx2_log`]).
pub const LOG_LEVEL_ENV: &str = "IOX2_LOG_LEVEL";

/// Longest path of a listener's unix datagram socket (`<root>/<prefix><listener id>.event`):
/// `sun_path` holds 108 bytes on Linux, one of them the terminating NUL.
pub const SOCKET_PATH_MAX: usize = 107;

/// Bytes of a listener's socket path after the run prefix: a listener id (a `u128` in
/// decimal, at most 39 digits) and `.event`.
const SOCKET_NAME_TAIL: usize = 39 + ".event".len();

/// The effective user id of this process.
fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The iceoryx2 root directory of this user's runs, with a trailing `/`: the value of
/// [`ROOT_ENV`] (`PMPC_ICEORYX2_ROOT`) if it is set and not empty, else
/// `/tmp/iceoryx2-<effective uid>/`. It holds `services/`, `nodes/` and the event sockets.
///
/// Per user because iceoryx2 creates its root owner-only: with one fixed root (iceoryx2's
/// default `/tmp/iceoryx2/`) the first user's root keeps every other user from creating
/// nodes (`NodeCreationFailure::InternalError`). Not under `$XDG_RUNTIME_DIR`: the three
/// processes of a run must compute the same root, and the effective uid is the same for all
/// of them whereas `XDG_RUNTIME_DIR` differs or is missing between a login shell, `sudo`,
/// cron and service managers (which would split one run in two); it is also removed at
/// logout and longer, and the event socket paths are limited to [`SOCKET_PATH_MAX`] bytes.
///
/// Every function of this module that touches the root goes through this one, and so do the
/// tests. A malformed override is reported by [`make_node`] ([`ServiceError::InvalidRoot`]).
pub fn iceoryx2_root() -> PathBuf {
    let given = std::env::var(ROOT_ENV).unwrap_or_default();
    let mut root = if given.is_empty() {
        format!("/tmp/iceoryx2-{}/", euid())
    } else {
        given
    };
    if !root.ends_with('/') {
        root.push('/');
    }
    PathBuf::from(root)
}

/// Checks that [`iceoryx2_root`] can hold the files of run `run`: an absolute path that
/// iceoryx2 accepts, short enough for the run's event socket paths ([`SOCKET_PATH_MAX`]).
pub fn check_root_setting(run: &RunId) -> Result<(), ServiceError> {
    let root = iceoryx2_root();
    let shown = root.to_string_lossy().into_owned();
    let fail = |problem: String| {
        Err(ServiceError::InvalidRoot {
            path: shown.clone(),
            problem,
        })
    };
    if !root.is_absolute() {
        return fail("not an absolute path".to_owned());
    }
    let Some(text) = root.to_str() else {
        return fail("not valid UTF-8".to_owned());
    };
    if Path::new(text.as_bytes()).is_err() {
        return fail("not a path iceoryx2 accepts (too long or a forbidden character)".to_owned());
    }
    let longest = text.len() + run.prefix().len() + SOCKET_NAME_TAIL;
    if longest > SOCKET_PATH_MAX {
        let most = SOCKET_PATH_MAX.saturating_sub(run.prefix().len() + SOCKET_NAME_TAIL);
        return fail(format!(
            "{} bytes long; with run id {run} ({} characters) its event socket paths would reach {longest} bytes, more than the {SOCKET_PATH_MAX} a unix socket allows: use a root of at most {most} bytes or a shorter run id",
            text.len(),
            run.as_str().len()
        ));
    }
    Ok(())
}

/// The iceoryx2 log level of the project's processes: [`LOG_LEVEL_ENV`] (`IOX2_LOG_LEVEL`:
/// trace, debug, info, warn, error or fatal, any case) if set to one of those, else
/// [`LogLevel::Error`].
///
/// Why not iceoryx2's default (info): iceoryx2 logs expected events of a crashed peer as
/// warnings (e.g. "Detected dead node ... Trying to cleanup stale resources" when a killed
/// guidance's ports are found), with the `Debug` form of the object concerned as the origin
/// (5-6 KB of service config per line), and "No config file was loaded" when a dead node's
/// cleanup falls back to iceoryx2's global config. The project reports every failure itself
/// through [`ServiceError`]; iceoryx2's errors ("this should never happen", corrupted
/// system) are still shown.
pub fn project_log_level() -> LogLevel {
    static LEVEL: std::sync::OnceLock<LogLevel> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        match std::env::var(LOG_LEVEL_ENV)
            .unwrap_or_default()
            .to_ascii_lowercase()
            .as_str()
        {
            "trace" => LogLevel::Trace,
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" => LogLevel::Warn,
            "fatal" => LogLevel::Fatal,
            // Unset, "error", or a value iceoryx2 would not know either.
            _ => LogLevel::Error,
        }
    })
}

/// Sets iceoryx2's log level to [`project_log_level`], once per process. Called by
/// [`run_config`], through which every node, node list and cleanup of the project goes, so
/// every process gets it before iceoryx2 can log anything.
pub fn quiet_iceoryx2_log() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level(project_log_level()));
}

/// The iceoryx2 config of a run: [`Config::default()`] with the root [`iceoryx2_root`] and
/// the global prefix [`RunId::prefix`]. Also sets iceoryx2's log level
/// ([`quiet_iceoryx2_log`]).
pub fn run_config(run: &RunId) -> Config {
    quiet_iceoryx2_log();
    let mut config = Config::default();
    // A root iceoryx2 refuses keeps iceoryx2's default here; `make_node` refuses to start
    // with it (`check_root_setting`), so no run ever uses the fallback.
    if let Some(root) = iceoryx2_root()
        .to_str()
        .and_then(|r| Path::new(r.as_bytes()).ok())
    {
        config.global.set_root_path(&root);
    }
    // A validated run id gives a prefix of at most 38 bytes of [a-z0-9_-]: always a valid
    // file name.
    config.global.prefix = FileName::new(run.prefix().as_bytes())
        .expect("a validated run id always yields a valid iceoryx2 prefix");
    config
}

/// Outcome of a dead-node scan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes of the run whose process is alive.
    pub alive: usize,
    /// Dead nodes whose stale resources were removed.
    pub cleaned: usize,
    /// Dead nodes whose stale resources could not be removed.
    pub failed: usize,
    /// Nodes whose state could not be determined (no permission, or half created/removed).
    pub undetermined: usize,
    /// Leftover files removed by [`cleanup_run`] after the node scan.
    pub removed_files: usize,
}

/// How many nodes of the run are alive (nothing is removed).
fn live_node_count(run: &RunId, config: &Config) -> Result<usize, ServiceError> {
    if !ice_path_to_std(&config.global.node_dir()).exists() {
        return Ok(0);
    }
    let mut alive = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(_) = state {
            alive += 1;
        }
        CallbackProgression::Continue
    })
    .map_err(|source| ServiceError::ListNodes {
        run: run.to_string(),
        source,
    })?;
    Ok(alive)
}

fn clean_dead_nodes(run: &RunId, config: &Config) -> Result<CleanupReport, ServiceError> {
    let mut report = CleanupReport::default();
    let node_dir = ice_path_to_std(&config.global.node_dir());
    if !node_dir.exists() {
        // Nothing was ever created under this root: nothing to list.
        return Ok(report);
    }
    let mut first_failure = None;
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => {
                match view.blocking_remove_stale_resources(qos::CLEANUP_TIMEOUT) {
                    Ok(()) => report.cleaned += 1,
                    Err(e) => {
                        report.failed += 1;
                        first_failure.get_or_insert(e);
                    }
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.undetermined += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|source| ServiceError::ListNodes {
        run: run.to_string(),
        source,
    })?;
    match first_failure {
        None => Ok(report),
        Some(source) => Err(ServiceError::DeadNodeCleanup {
            run: run.to_string(),
            failed: report.failed,
            source,
        }),
    }
}

/// Creates the node `name` of run `run`.
///
/// First refuses a bad or unsafe iceoryx2 root ([`check_root_setting`], [`check_root_dir`])
/// and a run id another user's run has ([`ServiceError::RunIdOfAnotherUser`]), sweeps the
/// dead runs of other ids ([`sweep_dead_runs`], at most [`SWEEP_BUDGET`]), removes the stale
/// resources of dead nodes of this run (a crashed predecessor's publisher would otherwise
/// occupy one of the [`qos::MAX_PUBLISHERS`] slots; a killed process's node never blocks its
/// restart), silently on success; then refuses a second live node of the same name
/// ([`ServiceError::NodeNameTaken`]), creates the node with [`run_config`] and makes the
/// run's node-id counter owner-only (see the module docs).
///
/// Two processes creating the same name at the same instant: both may pass the first check
/// before either node exists, so each looks again once its own node exists and gives way if
/// another live node of the name is listed. The one whose second look comes first either
/// sees the other (both give way: nothing runs twice, both exit with the error) or does not,
/// and then the other's node was not created yet, so the other's second look, which comes
/// after its creation, sees the first one's node and gives way. So at most one survives; if
/// both give way, start one again. Not covered: a node whose details iceoryx2 cannot read
/// (another user's, or corrupted), which the list does not name.
pub fn make_node(run: &RunId, name: &str) -> Result<Node<ipc::Service>, ServiceError> {
    let config = run_config(run);
    let node_name = NodeName::new(name).map_err(|source| ServiceError::InvalidNodeName {
        run: run.to_string(),
        name: name.to_owned(),
        source,
    })?;
    check_root_setting(run)?;
    check_root_dir(&config)?;
    check_run_owner(run)?;
    // Leftovers of other runs whose processes all died: nobody else would remove them.
    sweep_dead_runs(Some(run), SWEEP_MIN_AGE, SWEEP_BUDGET);
    clean_dead_nodes(run, &config)?;
    refuse_live_namesake(run, &config, name, None)?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|source| ServiceError::CreateNode {
            run: run.to_string(),
            name: name.to_owned(),
            source,
        })?;
    // On refusal the node is dropped here, which removes it again.
    refuse_live_namesake(run, &config, name, Some(&node))?;
    restrict_node_counter(run);
    Ok(node)
}

/// Refuses when the run has a live node named `name` other than `mine` (see [`make_node`]
/// for the race the second call, with `mine`, settles).
fn refuse_live_namesake(
    run: &RunId,
    config: &Config,
    name: &str,
    mine: Option<&Node<ipc::Service>>,
) -> Result<(), ServiceError> {
    if !ice_path_to_std(&config.global.node_dir()).exists() {
        return Ok(());
    }
    let mut blocking = Vec::new();
    let listed = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(v) = &state
            && v.details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
            && mine.is_none_or(|n| n.id() != v.id())
        {
            blocking.push(v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32));
        }
        CallbackProgression::Continue
    });
    // An unreadable node list is not a reason to refuse: creating the node reports the
    // real problem.
    if listed.is_err() || blocking.is_empty() {
        return Ok(());
    }
    Err(ServiceError::NodeNameTaken {
        run: run.to_string(),
        name: name.to_owned(),
        pids: blocking.into_iter().flatten().collect(),
    })
}

/// Whether `path` is owned by the effective user (false if it cannot be inspected).
fn owned_by_me(path: &StdPath) -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.uid() == euid())
}

/// Refuses a run id for which another user has files in [`SHM_DIR`]: shared memory names
/// carry the run prefix but not the iceoryx2 root, so two users' runs of one id would open
/// each other's segments (and fail on their owner-only modes).
fn check_run_owner(run: &RunId) -> Result<(), ServiceError> {
    use std::os::unix::fs::MetadataExt;
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &run.prefix(), 0, &mut files);
    let me = euid();
    for f in files {
        if let Ok(m) = std::fs::symlink_metadata(&f)
            && m.uid() != me
        {
            return Err(ServiceError::RunIdOfAnotherUser {
                run: run.to_string(),
                uid: m.uid(),
            });
        }
    }
    Ok(())
}

/// Makes the run's node-id counter segment (`*.global_mgmt`, which iceoryx2 creates
/// world-writable) owner-only. Files of other users are left alone.
fn restrict_node_counter(run: &RunId) {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &run.prefix(), 0, &mut files);
    let me = euid();
    for f in files {
        if !f.to_string_lossy().ends_with(".global_mgmt") {
            continue;
        }
        if let Ok(m) = std::fs::metadata(&f)
            && m.uid() == me
            && m.mode() & 0o077 != 0
        {
            let _ = std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600));
        }
    }
}

/// Checks that the iceoryx2 root directory of `config` ([`iceoryx2_root`]), if it
/// exists, is a directory owned by the current user or root that neither the group nor others
/// may write to, and that this user may write to. A missing root is fine: iceoryx2 creates
/// it owner-only.
pub fn check_root_dir(config: &Config) -> Result<(), ServiceError> {
    use std::os::unix::fs::MetadataExt;
    let path = ice_path_to_std(config.global.root_path());
    let m = match std::fs::symlink_metadata(&path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(ServiceError::UnsafeRoot {
                path,
                problem: format!("cannot inspect it: {e}"),
            });
        }
    };
    let me = euid();
    let problem = if !m.is_dir() {
        Some("it is not a directory (a symbolic link or a file)".to_owned())
    } else if m.uid() != me && m.uid() != 0 {
        Some(format!(
            "it is owned by uid {}, not by you (uid {me}) or root",
            m.uid()
        ))
    } else if m.mode() & 0o022 != 0 {
        Some(format!(
            "its mode {:o} lets the group or others write to it",
            m.mode() & 0o7777
        ))
    } else if m.uid() != me && !writable(&path) {
        // Root's root (e.g. `PMPC_ICEORYX2_ROOT` pointing at a folder of root): iceoryx2
        // would fail with a bare `NodeCreationFailure::InternalError`.
        Some(format!(
            "it belongs to root and you (uid {me}) cannot write to it; unset {ROOT_ENV} or point it at a folder of yours"
        ))
    } else {
        None
    };
    match problem {
        None => Ok(()),
        Some(problem) => Err(ServiceError::UnsafeRoot { path, problem }),
    }
}

/// Whether this process may create files in directory `dir`.
fn writable(dir: &StdPath) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a valid NUL-terminated path; access only reads it.
    unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) == 0 }
}

/// How long a dead run's newest file must be untouched before [`sweep_dead_runs`] (as
/// called by [`make_node`]) removes the run.
pub const SWEEP_MIN_AGE: Duration = Duration::from_secs(2);

/// How long the sweep of [`make_node`] may take: a dead run takes about 2-3 ms to remove,
/// so a backlog (many killed runs) is cleared over a few process starts instead of delaying
/// one of them.
pub const SWEEP_BUDGET: Duration = Duration::from_millis(25);

/// How long [`sweep_at_exit`] may take (it waits for another sweeper first).
pub const SWEEP_EXIT_BUDGET: Duration = Duration::from_millis(500);

/// How a process ends when its start was refused ([`ServiceError::is_start_refusal`]: a second
/// live process of its name in the run, or a run id or iceoryx2 root that cannot be used):
/// bad input, one line `<program>: <error>`, exit status 2. `None` for any other error.
pub fn refused_start(
    program: &str,
    error: Option<&ServiceError>,
) -> Option<std::process::ExitCode> {
    let refusal = error.filter(|e| e.is_start_refusal())?;
    eprintln!("{program}: {refusal}");
    Some(std::process::ExitCode::from(2))
}

/// What a process does last, once its node is gone, however its flight ended: the last
/// process of the run to exit removes the run's files ([`cleanup_run`]), then what killed
/// runs of other ids left behind ([`sweep_at_exit`]). Best effort: a file that cannot be
/// removed now is the next sweep's.
pub fn leave_run(run: &RunId) {
    let _ = cleanup_run(run);
    let _ = sweep_at_exit(run);
}

/// The sweep a process does when it ends, after its own node is gone and [`cleanup_run`]
/// ran for its run: what the time-boxed sweep of [`make_node`] left (a backlog after many
/// killed runs) is removed now, when a delay no longer matters. Waits for another process's
/// sweep to finish rather than skipping; at most [`SWEEP_EXIT_BUDGET`] in all.
pub fn sweep_at_exit(run: &RunId) -> SweepReport {
    let start = std::time::Instant::now();
    loop {
        let left = SWEEP_EXIT_BUDGET.saturating_sub(start.elapsed());
        let r = sweep_dead_runs(Some(run), SWEEP_MIN_AGE, left);
        if !r.skipped_busy || left.is_zero() {
            return r;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// What [`sweep_dead_runs`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Another process was sweeping: nothing was looked at.
    pub skipped_busy: bool,
    /// Runs found (by prefix), the excluded one not counted.
    pub runs_seen: usize,
    /// Runs whose files were removed (no live node, old enough).
    pub runs_removed: Vec<String>,
    /// Files removed.
    pub removed_files: usize,
    /// Runs kept because a node of theirs is alive or undetermined.
    pub runs_alive: usize,
    /// Runs kept because their newest file is younger than the minimum age.
    pub runs_young: usize,
    /// Runs whose cleanup failed (e.g. files of another user).
    pub runs_failed: usize,
    /// Dead runs left for a later sweep because the time budget was used up.
    pub runs_postponed: usize,
}

/// The run ids of every file of this user carrying a `pmpc_<run id>_` prefix in [`SHM_DIR`]
/// and the iceoryx2 root (3 levels deep), with the newest modification time of each run's
/// files.
fn runs_on_disk() -> std::collections::BTreeMap<String, std::time::SystemTime> {
    let root = iceoryx2_root();
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), PREFIX_BASE, 0, &mut files);
    collect_prefixed(&root, PREFIX_BASE, 3, &mut files);
    let mut runs = std::collections::BTreeMap::new();
    // Other users' runs are theirs to sweep: their nodes are not in this user's root, so
    // they would all look dead (and root could remove them).
    for f in files.into_iter().filter(|f| owned_by_me(f)) {
        let Some(name) = f.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        let Some(id) = name
            .strip_prefix(PREFIX_BASE)
            .and_then(|rest| rest.split_once('_'))
            .map(|(id, _)| id.to_owned())
        else {
            continue;
        };
        if validate_run_id(&id).is_err() {
            continue;
        }
        let mtime = std::fs::symlink_metadata(&f)
            .and_then(|m| m.modified())
            .unwrap_or(std::time::SystemTime::UNIX_EPOCH);
        let newest = runs.entry(id).or_insert(std::time::SystemTime::UNIX_EPOCH);
        if mtime > *newest {
            *newest = mtime;
        }
    }
    runs
}

/// Holds a non-blocking exclusive `flock` on a directory while alive.
struct DirLock(libc::c_int);

impl DirLock {
    fn try_lock(dir: &StdPath) -> Option<DirLock> {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        // SAFETY: `c` is a valid NUL-terminated path; the fd is closed in Drop.
        let fd = unsafe {
            libc::open(
                c.as_ptr(),
                libc::O_RDONLY | libc::O_DIRECTORY | libc::O_CLOEXEC,
            )
        };
        if fd < 0 {
            return None;
        }
        // SAFETY: `fd` is an open descriptor owned here.
        if unsafe { libc::flock(fd, libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            // SAFETY: as above.
            unsafe { libc::close(fd) };
            return None;
        }
        Some(DirLock(fd))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // SAFETY: the descriptor is owned by self; closing it releases the lock.
        unsafe { libc::close(self.0) };
    }
}

/// Removes the files of every dead run: runs (other than `except`) that have files in
/// [`SHM_DIR`] or the iceoryx2 root, no live (or undetermined) node, and whose newest file is
/// at least `min_age` old. Never fails: what cannot be removed (files of another user, a node
/// another process is cleaning up) is counted and left for the next sweep. When another
/// process is sweeping at the same time, returns at once with `skipped_busy`.
///
/// The oldest runs go first; once `budget` has passed, the remaining ones are left for the
/// next sweep (`runs_postponed`). iceoryx2's warnings about the half-removed services of a
/// dead run are silenced meanwhile (the sweep expects them).
pub fn sweep_dead_runs(except: Option<&RunId>, min_age: Duration, budget: Duration) -> SweepReport {
    sweep_runs_where(
        |id| except.is_none_or(|r| r.as_str() != id),
        min_age,
        budget,
    )
}

/// Lowers iceoryx2's log level to errors while alive (also when `IOX2_LOG_LEVEL` asks for
/// more); restores the project's level ([`project_log_level`]) on drop.
struct QuietLog;

impl QuietLog {
    fn error_only() -> QuietLog {
        quiet_iceoryx2_log();
        set_log_level(project_log_level().max(LogLevel::Error));
        QuietLog
    }
}

impl Drop for QuietLog {
    fn drop(&mut self) {
        set_log_level(project_log_level());
    }
}

/// [`sweep_dead_runs`] over the runs whose id passes `consider`.
fn sweep_runs_where(
    consider: impl Fn(&str) -> bool,
    min_age: Duration,
    budget: Duration,
) -> SweepReport {
    let started = std::time::Instant::now();
    let mut report = SweepReport::default();
    let root = iceoryx2_root();
    let _lock = if root.is_dir() {
        match DirLock::try_lock(&root) {
            Some(l) => Some(l),
            None => {
                report.skipped_busy = true;
                return report;
            }
        }
    } else {
        None
    };
    let now = std::time::SystemTime::now();
    let mut runs: Vec<(std::time::SystemTime, String)> =
        runs_on_disk().into_iter().map(|(id, t)| (t, id)).collect();
    runs.sort();
    let _quiet = QuietLog::error_only();
    for (newest, id) in runs {
        if !consider(&id) {
            continue;
        }
        report.runs_seen += 1;
        if now.duration_since(newest).unwrap_or_default() < min_age {
            report.runs_young += 1;
            continue;
        }
        if started.elapsed() >= budget {
            report.runs_postponed += 1;
            continue;
        }
        let Ok(run) = validate_run_id(&id) else {
            continue;
        };
        match cleanup_run(&run) {
            Ok(r) if r.alive > 0 || r.undetermined > 0 => report.runs_alive += 1,
            Ok(r) => {
                report.removed_files += r.removed_files;
                report.runs_removed.push(id);
            }
            Err(_) => report.runs_failed += 1,
        }
    }
    report
}

// ---------------------------------------------------------------------------------------------
// Peer liveness
// ---------------------------------------------------------------------------------------------

/// What the node list says about the nodes of one name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// At least one node of that name is alive.
    Alive,
    /// None is alive; at least one is dead (its process ended without removing it).
    Dead,
    /// No node of that name, and no node whose name could not be read.
    Absent,
    /// None is alive or dead, but some node's name could not be read (half created, or no
    /// permission): it may be this one.
    Unknown,
}

impl Liveness {
    /// Combines two instances of the same name: alive wins, then dead, then unknown.
    fn merge(self, other: Liveness) -> Liveness {
        use Liveness::*;
        match (self, other) {
            (Alive, _) | (_, Alive) => Alive,
            (Dead, _) | (_, Dead) => Dead,
            (Unknown, _) | (_, Unknown) => Unknown,
            _ => Absent,
        }
    }
}

/// The liveness of the nodes named `names` in the run of `config`, in the same order, from
/// one `Node::list` (a few directory reads; well under a millisecond for a run's handful of
/// nodes). `None` when the node list cannot be read.
pub fn liveness_of<const N: usize>(config: &Config, names: [&str; N]) -> Option<[Liveness; N]> {
    let mut out = [Liveness::Absent; N];
    let node_dir = ice_path_to_std(&config.global.node_dir());
    if !node_dir.exists() {
        return Some(out);
    }
    Node::<ipc::Service>::list(config, |state| {
        let (name, l) = match &state {
            NodeState::Alive(v) => (
                v.details().as_ref().map(|d| d.name().to_string()),
                Liveness::Alive,
            ),
            NodeState::Dead(v) => (
                v.details().as_ref().map(|d| d.name().to_string()),
                Liveness::Dead,
            ),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => (None, Liveness::Unknown),
        };
        match name {
            Some(n) => {
                for (i, want) in names.iter().enumerate() {
                    if n == *want {
                        out[i] = out[i].merge(l);
                    }
                }
            }
            None => {
                for o in out.iter_mut() {
                    *o = o.merge(Liveness::Unknown);
                }
            }
        }
        CallbackProgression::Continue
    })
    .ok()?;
    Some(out)
}

/// Cleans up after a run: removes the stale resources of the run's dead nodes and, when no
/// node of the run is left, every remaining file carrying the run's prefix (in particular
/// iceoryx2's persistent node-id counter, see the module docs).
///
/// Call it only when every process of the run has exited (launcher, tests). When nodes of
/// the run are still alive only dead nodes are cleaned and no file is removed; check
/// [`CleanupReport::alive`].
pub fn cleanup_run(run: &RunId) -> Result<CleanupReport, ServiceError> {
    let config = run_config(run);
    // While a process of the run lives, a dead peer's node stays as it is: the live ones
    // (the monitor) may still have to see it dead; the last process to exit removes it.
    let alive = live_node_count(run, &config)?;
    if alive > 0 {
        return Ok(CleanupReport {
            alive,
            ..CleanupReport::default()
        });
    }
    let mut report = clean_dead_nodes(run, &config)?;
    if report.alive > 0 || report.undetermined > 0 {
        return Ok(report);
    }
    let node_dir = ice_path_to_std(&config.global.node_dir());
    // Only this user's files: another user's files of the same id (refused by `make_node`,
    // but possible in a race) are not this run's.
    for path in run_resource_paths(run)
        .into_iter()
        .filter(|p| owned_by_me(p))
    {
        match std::fs::remove_file(&path) {
            Ok(()) => report.removed_files += 1,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(ServiceError::RemoveFile {
                    run: run.to_string(),
                    path,
                    source,
                });
            }
        }
        // A node details directory `nodes/<node id>/` only ever holds files of its node's
        // prefix: remove it once it is empty (fails harmlessly when it is not).
        if let Some(parent) = path.parent()
            && parent.parent() == Some(node_dir.as_path())
        {
            let _ = std::fs::remove_dir(parent);
        }
    }
    Ok(report)
}

fn ice_path_to_std(path: &Path) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(path.as_bytes()).into_owned())
}

fn collect_prefixed(dir: &StdPath, prefix: &str, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        } else if is_dir && depth > 0 {
            collect_prefixed(&path, prefix, depth - 1, out);
        }
    }
}

/// All files that belong to run `run`: entries of [`SHM_DIR`] and of the iceoryx2 root
/// directory ([`iceoryx2_root`], searched 3 levels deep) whose name starts with
/// [`RunId::prefix`]. Sorted. Empty when the run left nothing behind.
pub fn run_resource_paths(run: &RunId) -> Vec<PathBuf> {
    let prefix = run.prefix();
    let config = run_config(run);
    let mut out = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &prefix, 0, &mut out);
    collect_prefixed(
        &ice_path_to_std(config.global.root_path()),
        &prefix,
        3,
        &mut out,
    );
    out.sort();
    out.dedup();
    out
}

/// The `map_err` closure into the [`ServiceError`] variant `$variant` (one with `run`,
/// `service` and `source`), naming `$node`'s run and the service `$service`.
macro_rules! service_err {
    ($variant:ident, $node:expr, $service:expr) => {
        |source| ServiceError::$variant {
            run: run_of($node),
            service: $service.to_owned(),
            source,
        }
    };
}

// ---------------------------------------------------------------------------------------------
// Services and ports
// ---------------------------------------------------------------------------------------------

fn run_of(node: &Node<ipc::Service>) -> String {
    let prefix = node.config().global.prefix.as_str();
    prefix
        .strip_prefix(PREFIX_BASE)
        .and_then(|s| s.strip_suffix('_'))
        .unwrap_or(prefix)
        .to_owned()
}

fn service_name(node: &Node<ipc::Service>, service: &str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(service).map_err(service_err!(InvalidServiceName, node, service))
}

/// Opens (or creates) the publish-subscribe service `service` of payload `T` with the
/// project's [`qos`].
pub fn open_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<PubSub<T>, ServiceError> {
    node.service_builder(&service_name(node, service)?)
        .publish_subscribe::<T>()
        .max_publishers(qos::MAX_PUBLISHERS)
        .max_subscribers(qos::MAX_SUBSCRIBERS)
        .max_nodes(qos::MAX_NODES)
        .history_size(qos::HISTORY_SIZE)
        .subscriber_max_buffer_size(qos::buffer_size_for(std::mem::size_of::<T>()))
        .subscriber_max_borrowed_samples(qos::SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .enable_safe_overflow(qos::ENABLE_SAFE_OVERFLOW)
        .open_or_create()
        .map_err(service_err!(OpenPubSub, node, service))
}

/// Defines `$name(node, service)`: opens the publish-subscribe service `service` of `T`
/// ([`open_pubsub`]) and creates a `$port` on it with `$builder`.
macro_rules! pubsub_port {
    ($(#[$m:meta])* $name:ident: $port:ident by $builder:ident or $variant:ident) => {
        $(#[$m])*
        pub fn $name<T: Debug + ZeroCopySend + 'static>(
            node: &Node<ipc::Service>,
            service: &str,
        ) -> Result<$port<T>, ServiceError> {
            open_pubsub::<T>(node, service)?
                .$builder()
                .create()
                .map_err(service_err!($variant, node, service))
        }
    };
}

pubsub_port!(
    /// Opens the service `service` and creates a publisher on it. The publisher keeps the
    /// service open; the port factory is not needed afterwards.
    open_publisher: Publisher by publisher_builder or CreatePublisher
);

pubsub_port!(
    /// Opens the service `service` and creates a subscriber with the full
    /// [`qos::SUBSCRIBER_MAX_BUFFER_SIZE`] queue on it.
    open_subscriber: Subscriber by subscriber_builder or CreateSubscriber
);

/// [`open_publisher`] on the service of `T` ([`Topic::SERVICE`]).
pub fn publisher_for<T: Topic>(node: &Node<ipc::Service>) -> Result<Publisher<T>, ServiceError> {
    open_publisher::<T>(node, T::SERVICE)
}

/// [`open_subscriber`] on the service of `T` ([`Topic::SERVICE`]).
pub fn subscriber_for<T: Topic>(node: &Node<ipc::Service>) -> Result<Subscriber<T>, ServiceError> {
    open_subscriber::<T>(node, T::SERVICE)
}

/// Opens (or creates) the event service `service` with the project's [`qos`]: no deadline,
/// ids up to [`qos::EVENT_ID_MAX_VALUE`], [`event_id::NOTIFIER_DROPPED`] and
/// [`event_id::NOTIFIER_DEAD`] emitted automatically.
pub fn open_event(node: &Node<ipc::Service>, service: &str) -> Result<Event, ServiceError> {
    node.service_builder(&service_name(node, service)?)
        .event()
        .max_notifiers(qos::MAX_NOTIFIERS)
        .max_listeners(qos::MAX_LISTENERS)
        .max_nodes(qos::MAX_NODES)
        .event_id_max_value(qos::EVENT_ID_MAX_VALUE)
        .disable_deadline()
        .disable_notifier_created_event()
        .notifier_dropped_event(event_id::NOTIFIER_DROPPED)
        .notifier_dead_event(event_id::NOTIFIER_DEAD)
        .open_or_create()
        .map_err(service_err!(OpenEvent, node, service))
}

/// Opens the event service `service` and creates a notifier whose `notify()` sends
/// [`event_id::DATA`].
pub fn open_notifier(node: &Node<ipc::Service>, service: &str) -> Result<Notifier, ServiceError> {
    let event = open_event(node, service)?;
    event
        .notifier_builder()
        .default_event_id(event_id::DATA)
        .create()
        .map_err(service_err!(CreateNotifier, node, service))
}

/// Opens the event service `service` and creates a listener on it.
pub fn open_listener(node: &Node<ipc::Service>, service: &str) -> Result<Listener, ServiceError> {
    open_event(node, service)?
        .listener_builder()
        .create()
        .map_err(service_err!(CreateListener, node, service))
}

// ---------------------------------------------------------------------------------------------
// Convenience operations
// ---------------------------------------------------------------------------------------------

/// Sends `value` (zero-copy loan, write, send). Returns the number of subscribers reached.
pub fn publish<T: Debug + ZeroCopySend + 'static>(
    publisher: &Publisher<T>,
    value: T,
) -> Result<usize, ServiceError> {
    let sample = publisher.loan_uninit().map_err(ServiceError::Loan)?;
    sample
        .write_payload(value)
        .send()
        .map_err(ServiceError::Send)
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
    pub fn preload(&self) -> Result<(), ServiceError> {
        let mut next = self.next.borrow_mut();
        if next.is_none() {
            *next = Some(self.publisher.loan_uninit().map_err(ServiceError::Loan)?);
        }
        Ok(())
    }

    /// Publishes `value` in the preloaded sample (loaning one now if none is), as
    /// [`publish`]; the next sample is not loaned (call [`Preloaned::preload`] for that).
    pub fn publish(&self, value: T) -> Result<usize, ServiceError> {
        let loaned = self.next.borrow_mut().take();
        let sample = match loaned {
            Some(s) => s,
            None => self.publisher.loan_uninit().map_err(ServiceError::Loan)?,
        };
        sample
            .write_payload(value)
            .send()
            .map_err(ServiceError::Send)
    }
}

/// Drains the subscriber's queue and returns the newest message with the number of
/// messages drained (including the returned one), or `None` if the queue was empty.
pub fn receive_latest<T: Debug + ZeroCopySend + Copy + 'static>(
    subscriber: &Subscriber<T>,
) -> Result<Option<(T, usize)>, ServiceError> {
    let mut latest = None;
    let mut count = 0;
    while let Some(sample) = subscriber.receive().map_err(ServiceError::Receive)? {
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
pub fn wait_event(listener: &Listener, timeout: Option<Duration>) -> Result<Wake, ServiceError> {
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
    .map_err(ServiceError::Wait)?;
    Ok(wake)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    static COUNTER: AtomicUsize = AtomicUsize::new(0);

    /// A run id unique to this process and call.
    fn unique_run(tag: &str) -> RunId {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        validate_run_id(&format!("t{}-{tag}-{n}", std::process::id())).unwrap()
    }

    fn state(run: &RunId, seq: u64) -> StateSample {
        StateSample {
            run_id: run.hash(),
            seq,
            tick: seq,
            t_s: seq as f64 * 0.01,
            x: [6.4e6, 0.0, 0.0, 100.0, 1.5, 0.0, 1.0e5],
            engine_on: 1,
            ..StateSample::zeroed()
        }
    }

    #[test]
    fn run_id_validation() {
        for ok in ["a", "0", "run-1", "2024-06-01-abc", &"x".repeat(32)] {
            let run = validate_run_id(ok).unwrap();
            assert_eq!(run.as_str(), ok);
            assert_eq!(run.prefix(), format!("pmpc_{ok}_"));
        }
        for bad in ["", "-a", "Run", "a_b", "a b", "a/b", "ä", &"x".repeat(33)] {
            let err = validate_run_id(bad).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains("run id"), "{msg}");
            assert!(msg.contains("[a-z0-9-]"), "{msg}");
        }
        assert!("ok-1".parse::<RunId>().is_ok());
    }

    #[test]
    fn run_id_hash_is_fnv1a() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
        let a = validate_run_id("foobar").unwrap();
        assert_eq!(a.hash(), 0x8594_4171_f739_67e8);
        assert_ne!(a.hash(), validate_run_id("foobaz").unwrap().hash());
    }

    #[test]
    fn errors_are_send_sync() {
        fn check<T: Send + Sync + std::error::Error + 'static>() {}
        check::<ServiceError>();
    }

    #[test]
    fn config_carries_prefix() {
        let run = validate_run_id("cfg-1").unwrap();
        assert_eq!(run_config(&run).global.prefix.as_str(), "pmpc_cfg-1_");
    }

    #[test]
    fn pubsub_roundtrip_isolation_and_no_leak() {
        let run_a = unique_run("a");
        let run_b = unique_run("b");
        {
            let plant = make_node(&run_a, "plant").unwrap();
            let guidance = make_node(&run_a, "guidance").unwrap();
            let other = make_node(&run_b, "plant").unwrap();

            let publisher = publisher_for::<StateSample>(&plant).unwrap();
            let subscriber = subscriber_for::<StateSample>(&guidance).unwrap();
            let foreign = subscriber_for::<StateSample>(&other).unwrap();
            let notifier = open_notifier(&plant, STATE_EVENT).unwrap();
            let listener = open_listener(&guidance, STATE_EVENT).unwrap();
            let foreign_listener = open_listener(&other, STATE_EVENT).unwrap();

            assert!(!run_resource_paths(&run_a).is_empty());

            let sent = state(&run_a, 7);
            assert_eq!(publish(&publisher, sent).unwrap(), 1);
            notifier.notify().unwrap();

            let wake = wait_event(&listener, Some(Duration::from_secs(2))).unwrap();
            assert_eq!(wake.data, 1);
            let sample = subscriber.receive().unwrap().expect("sample");
            assert_eq!(*sample.payload(), sent);
            assert_eq!(sample.payload().is_valid(run_a.hash()), Ok(()));
            drop(sample);
            assert!(subscriber.receive().unwrap().is_none());

            // The other run shares the service names but sees nothing.
            assert!(foreign.receive().unwrap().is_none());
            assert!(
                wait_event(&foreign_listener, Some(Duration::ZERO))
                    .unwrap()
                    .is_empty()
            );
            // And a message of the other run would be rejected by the validator.
            assert!(sent.is_valid(run_b.hash()).is_err());

            // Newest-wins draining.
            for seq in 10..15 {
                publish(&publisher, state(&run_a, seq)).unwrap();
            }
            let (latest, n) = receive_latest(&subscriber).unwrap().unwrap();
            assert_eq!((latest.seq, n), (14, 5));
            assert!(receive_latest(&subscriber).unwrap().is_none());
        }
        // Everything dropped: only iceoryx2's persistent node-id counter segment remains.
        let left = run_resource_paths(&run_a);
        assert!(
            left.iter()
                .all(|p| p.to_string_lossy().ends_with(".global_mgmt")),
            "leaked: {left:?}"
        );
        let report = cleanup_empties(&run_a);
        assert_eq!((report.alive, report.failed), (0, 0));
        cleanup_empties(&run_b);
    }

    #[test]
    fn all_topics_and_qos_agree() {
        let run = unique_run("qos");
        {
            let (a, b) = two_nodes(&run, ["guidance", "monitor"]);
            let _p1 = publisher_for::<GuidanceCommand>(&a).unwrap();
            // A restarted guidance may overlap its predecessor...
            let _p2 = publisher_for::<GuidanceCommand>(&b).unwrap();
            // ...but a third publisher is refused.
            assert!(matches!(
                publisher_for::<GuidanceCommand>(&b),
                Err(ServiceError::CreatePublisher { .. })
            ));
            let _s = subscriber_for::<TickReport>(&b).unwrap();
            let _p = publisher_for::<TickReport>(&a).unwrap();
            let _c = subscriber_for::<CycleReport>(&b).unwrap();
            let _c2 = publisher_for::<CycleReport>(&a).unwrap();
            // A wrong payload type on an existing service is refused with context.
            let err = open_subscriber::<TickReport>(&b, COMMAND).unwrap_err();
            let msg = err.to_string();
            assert!(
                msg.contains("command") && msg.contains(run.as_str()),
                "{msg}"
            );
        }
        cleanup_empties(&run);
    }

    #[test]
    fn invalid_names_are_reported() {
        let run = unique_run("names");
        assert!(matches!(
            make_node(&run, &"n".repeat(200)),
            Err(ServiceError::InvalidNodeName { .. })
        ));
        {
            let node = make_node(&run, "probe").unwrap();
            assert!(matches!(
                open_publisher::<StateSample>(&node, ""),
                Err(ServiceError::InvalidServiceName { .. })
            ));
        }
        cleanup_run(&run).unwrap();
    }

    #[test]
    fn liveness_alive_dead_absent() {
        let run = unique_run("live");
        let config = run_config(&run);
        assert_eq!(
            liveness_of(&config, ["plant", "guidance"]),
            Some([Liveness::Absent, Liveness::Absent])
        );
        {
            let _plant = make_node(&run, "plant").unwrap();
            let t = std::time::Instant::now();
            let l = liveness_of(&config, ["plant", "guidance"]);
            println!("liveness_of with one node: {:?}", t.elapsed());
            assert_eq!(l, Some([Liveness::Alive, Liveness::Absent]));
        }
        crash_in_child(&run);
        assert_eq!(
            liveness_of(&config, ["plant", "guidance"]),
            Some([Liveness::Absent, Liveness::Dead])
        );
        {
            // A restarted guidance next to its dead predecessor: alive wins.
            let config_no_cleanup = run_config(&run);
            let _g = NodeBuilder::new()
                .name(&NodeName::new("guidance").unwrap())
                .config(&config_no_cleanup)
                .create::<ipc::Service>()
                .unwrap();
            assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Alive]));
        }
        cleanup_empties(&run);
    }

    #[test]
    fn sweep_removes_old_dead_runs_only() {
        let dead = unique_run("sweep-dead");
        let live = unique_run("sweep-live");
        crash_in_child(&dead);
        let crashed = run_resource_paths(&dead);
        assert!(!crashed.is_empty());
        let node = make_node(&live, "plant").unwrap();
        let _p = publisher_for::<StateSample>(&node).unwrap();
        // Young leftovers are kept (another process may just be creating that run's node).
        // Only this test's runs: a zero-age sweep of everything would race other tests
        // that inspect their fresh leftovers.
        let mine = |id: &str| id == dead.as_str() || id == live.as_str();
        let r = loop {
            let r = sweep_runs_where(mine, Duration::from_secs(3600), Duration::from_secs(10));
            if !r.skipped_busy {
                break r;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        assert!(!r.runs_removed.contains(&dead.to_string()), "{r:?}");
        assert_eq!(run_resource_paths(&dead), crashed);
        // Old enough: the dead run goes, the live one stays.
        let r = loop {
            let r = sweep_runs_where(mine, Duration::ZERO, Duration::from_secs(10));
            if !r.skipped_busy {
                break r;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        println!("{r:?}");
        assert!(r.runs_removed.contains(&dead.to_string()), "{r:?}");
        assert!(!r.runs_removed.contains(&live.to_string()), "{r:?}");
        assert!(run_resource_paths(&dead).is_empty());
        assert!(!run_resource_paths(&live).is_empty());
        drop(_p);
        drop(node);
        cleanup_run(&live).unwrap();
    }

    #[test]
    fn run_files_are_owner_only() {
        use std::os::unix::fs::PermissionsExt;
        let run = unique_run("perm");
        {
            let (a, b) = two_nodes(&run, ["plant", "guidance"]);
            // Every kind of port, kept open while the files are checked.
            let _ports = (
                publisher_for::<StateSample>(&a).unwrap(),
                subscriber_for::<StateSample>(&b).unwrap(),
                open_notifier(&a, STATE_EVENT).unwrap(),
                open_listener(&b, STATE_EVENT).unwrap(),
            );
            let files = run_resource_paths(&run);
            assert!(
                files
                    .iter()
                    .any(|f| f.to_string_lossy().ends_with(".global_mgmt"))
            );
            for f in &files {
                let mode = std::fs::symlink_metadata(f).unwrap().permissions().mode();
                assert_eq!(
                    mode & 0o077,
                    0,
                    "{} has mode {:o}",
                    f.display(),
                    mode & 0o7777
                );
            }
        }
        cleanup_run(&run).unwrap();
        assert!(check_root_dir(&run_config(&run)).is_ok());
    }

    #[test]
    fn a_second_live_node_of_a_name_is_refused_a_dead_one_is_not() {
        let run = unique_run("twice");
        {
            let first = make_node(&run, "plant").unwrap();
            let err = make_node(&run, "plant").unwrap_err();
            assert!(err.is_start_refusal(), "{err:?}");
            let msg = err.to_string();
            assert!(
                msg.starts_with("--run-id: run ")
                    && msg.contains(run.as_str())
                    && msg.contains("already has a live plant")
                    && msg.contains(&format!("pid {}", std::process::id())),
                "{msg}"
            );
            // Other names of the run are not affected.
            let _g = make_node(&run, "guidance").unwrap();
            drop(first);
            // Gone: the name is free again.
            let _again = make_node(&run, "plant").unwrap();
        }
        // A killed guidance (dead node) does not block its restart.
        crash_in_child(&run);
        let config = run_config(&run);
        assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Dead]));
        {
            let _restarted = make_node(&run, "guidance").unwrap();
            assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Alive]));
        }
        cleanup_empties(&run);
    }

    #[test]
    fn two_nodes_of_a_name_created_at_once_never_both_survive() {
        let run = unique_run("race");
        let mut survived = [0usize; 3];
        for _ in 0..20 {
            let barrier = std::sync::Barrier::new(2);
            let (a, b) = std::thread::scope(|s| {
                let go = || {
                    barrier.wait();
                    make_node(&run, "guidance")
                };
                let a = s.spawn(go);
                let b = s.spawn(go);
                (a.join().unwrap(), b.join().unwrap())
            });
            for r in [&a, &b] {
                if let Err(e) = r {
                    assert!(
                        matches!(e, ServiceError::NodeNameTaken { .. }),
                        "unexpected error: {e:?}"
                    );
                }
            }
            survived[usize::from(a.is_ok()) + usize::from(b.is_ok())] += 1;
        }
        println!("survivors 0/1/2: {survived:?}");
        assert_eq!(survived[2], 0, "both nodes survived: {survived:?}");
        cleanup_run(&run).unwrap();
    }

    #[test]
    fn the_root_is_per_user_and_used_everywhere() {
        if std::env::var_os(ROOT_ENV).is_some() {
            println!("skipped: {ROOT_ENV} is set");
            return;
        }
        let root = iceoryx2_root();
        assert_eq!(
            root,
            PathBuf::from(format!("/tmp/iceoryx2-{}/", euid())),
            "default root"
        );
        let run = unique_run("root");
        assert_eq!(
            ice_path_to_std(run_config(&run).global.root_path()),
            root,
            "run_config's root"
        );
        {
            let _n = make_node(&run, "probe").unwrap();
            let files = run_resource_paths(&run);
            assert!(
                files.iter().any(|f| f.starts_with(&root)),
                "no file under {}: {files:?}",
                root.display()
            );
            assert!(
                files
                    .iter()
                    .all(|f| f.starts_with(&root) || f.starts_with(SHM_DIR)),
                "{files:?}"
            );
        }
        cleanup_run(&run).unwrap();
        // The longest run id fits the default root of every uid below 10^9.
        let long = validate_run_id(&"x".repeat(RUN_ID_MAX_LEN)).unwrap();
        assert_eq!(
            "/tmp/iceoryx2-999999999/".len() + long.prefix().len() + SOCKET_NAME_TAIL,
            SOCKET_PATH_MAX
        );
    }

    const ROOT_CHILD_ENV: &str = "PMPC_SERVICE_TEST_ROOT_RUN";

    /// Helper run in a child process by `root_override`: creates a node under the root given
    /// in [`ROOT_ENV`] and prints its files, or prints the error.
    #[test]
    fn root_child() {
        let Some(run) = child_run(ROOT_CHILD_ENV) else {
            return;
        };
        match make_node(&run, "probe") {
            Ok(node) => {
                for f in run_resource_paths(&run) {
                    println!("FILE {}", f.display());
                }
                drop(node);
                cleanup_run(&run).unwrap();
            }
            Err(e) => println!("ERROR {e} REFUSAL {}", e.is_start_refusal()),
        }
    }

    #[test]
    fn root_override() {
        let run = unique_run("override");
        let dir = std::env::temp_dir().join(format!("pmpc-root-{}", std::process::id()));
        let child = |root: &str| {
            let out = std::process::Command::new(std::env::current_exe().unwrap())
                .args(["--exact", "service::tests::root_child", "--nocapture"])
                .env(ROOT_CHILD_ENV, run.as_str())
                .env(ROOT_ENV, root)
                .output()
                .unwrap();
            assert!(out.status.success(), "{out:?}");
            String::from_utf8_lossy(&out.stdout).into_owned()
        };
        let text = child(dir.to_str().unwrap());
        let _ = std::fs::remove_dir_all(&dir);
        let files: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("FILE "))
            .collect();
        assert!(
            files.iter().any(|f| f.starts_with(dir.to_str().unwrap())),
            "{text}"
        );
        assert!(!files.iter().any(|f| f.contains("/iceoryx2-")), "{text}");
        // A relative root, and one too long for the event sockets, are refused.
        let text = child("relative/root");
        assert!(
            text.contains("ERROR PMPC_ICEORYX2_ROOT: iceoryx2 root \"relative/root/\": not an absolute path REFUSAL true"),
            "{text}"
        );
        let text = child(&format!("/tmp/{}", "r".repeat(80)));
        assert!(
            text.contains("unix socket allows") && text.contains("REFUSAL true"),
            "{text}"
        );
        assert!(run_resource_paths(&run).is_empty());
    }

    #[test]
    fn default_log_level_is_error() {
        if std::env::var_os(LOG_LEVEL_ENV).is_some() {
            println!("skipped: {LOG_LEVEL_ENV} is set");
            return;
        }
        assert_eq!(project_log_level(), LogLevel::Error);
    }

    const CRASH_ENV: &str = "PMPC_SERVICE_TEST_CRASH_RUN";

    /// Runs [`crash_child`] for `run` in a child process: leaves a dead guidance node with open
    /// ports.
    fn crash_in_child(run: &RunId) {
        let status = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "service::tests::crash_child", "--nocapture"])
            .env(CRASH_ENV, run.as_str())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// The run given to a helper child process in `env`, if this process is that child.
    fn child_run(env: &str) -> Option<RunId> {
        let run = std::env::var(env).ok()?;
        Some(validate_run_id(&run).unwrap())
    }

    /// Two nodes of `run`, named `names`.
    fn two_nodes(run: &RunId, names: [&str; 2]) -> (Node<ipc::Service>, Node<ipc::Service>) {
        (
            make_node(run, names[0]).unwrap(),
            make_node(run, names[1]).unwrap(),
        )
    }

    /// Cleans `run` up and checks that nothing is left.
    fn cleanup_empties(run: &RunId) -> CleanupReport {
        let report = cleanup_run(run).unwrap();
        assert!(
            run_resource_paths(run).is_empty(),
            "{:?}",
            run_resource_paths(run)
        );
        report
    }

    /// Helper run in a child process by `dead_node_cleanup`: opens ports, then exits without
    /// running any destructor, like a crash.
    #[test]
    fn crash_child() {
        let Some(run) = child_run(CRASH_ENV) else {
            return;
        };
        let node = make_node(&run, "guidance").unwrap();
        let publisher = publisher_for::<GuidanceCommand>(&node).unwrap();
        let subscriber = subscriber_for::<StateSample>(&node).unwrap();
        let notifier = open_notifier(&node, COMMAND_EVENT).unwrap();
        let listener = open_listener(&node, STATE_EVENT).unwrap();
        std::mem::forget((node, publisher, subscriber, notifier, listener));
        std::process::exit(0);
    }

    #[test]
    fn dead_node_cleanup() {
        let run = unique_run("crash");
        crash_in_child(&run);
        assert!(!run_resource_paths(&run).is_empty());
        {
            // The crashed guidance's publisher slot is recovered by make_node's cleanup: two
            // new publishers fit.
            let node = make_node(&run, "guidance").unwrap();
            let _p1 = publisher_for::<GuidanceCommand>(&node).unwrap();
            let _p2 = publisher_for::<GuidanceCommand>(&node).unwrap();
            let _s = subscriber_for::<StateSample>(&node).unwrap();
            let _n = open_notifier(&node, COMMAND_EVENT).unwrap();
        }
        let report = cleanup_empties(&run);
        assert_eq!((report.alive, report.failed), (0, 0));
    }
}
