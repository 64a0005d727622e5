//! The errors of the service operations, one type per operation: the run id
//! ([`RunIdError`]), starting a process's node ([`StartError`], whose refusals caused by the
//! user's input are [`StartRefusal`]), opening services and ports ([`PortError`]), moving
//! samples and notifications ([`TransferError`]) and cleaning up a run ([`CleanupError`]).
//! [`ServiceError`] is any of them, for callers that do several.

use super::*;

/// A malformed run id.
#[derive(Debug, thiserror::Error)]
#[error("invalid run id {given:?}: {problem}; a run id is {RUN_ID_FORM}")]
pub struct RunIdError {
    /// The rejected string.
    pub given: String,
    /// What is wrong with it.
    pub problem: &'static str,
}

/// A refusal to start caused by the user's input (run id, environment), not a fault: the
/// binaries report it as bad input (one line, exit status 2; see [`refused_start`]).
#[derive(Debug, thiserror::Error)]
pub enum StartRefusal {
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
}

/// The iceoryx2 root directory is not safe to use: another user owns it or may write to it.
#[derive(Debug, thiserror::Error)]
#[error(
    "iceoryx2 root {path}: {problem}; remove it or fix its owner and mode (0755 or stricter, owned by you or root)"
)]
pub struct UnsafeRoot {
    /// The directory.
    pub path: PathBuf,
    /// What is wrong with it.
    pub problem: String,
}

/// Why [`make_node`] could not start a process's node.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The start was refused: the user's input does not allow it.
    #[error(transparent)]
    Refused(#[from] StartRefusal),
    /// The iceoryx2 root directory is not safe to use.
    #[error(transparent)]
    UnsafeRoot(#[from] UnsafeRoot),
    /// The dead nodes of the run could not be listed or cleaned up.
    #[error(transparent)]
    Cleanup(#[from] CleanupError),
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
}

impl StartError {
    /// The refusal, if the start was refused because of the user's input.
    pub fn refusal(&self) -> Option<&StartRefusal> {
        match self {
            StartError::Refused(r) => Some(r),
            _ => None,
        }
    }
}

/// Why a run's nodes could not be listed or its leftovers removed ([`cleanup_run`], and
/// the dead-node cleanup of [`make_node`]).
#[derive(Debug, thiserror::Error)]
pub enum CleanupError {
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

/// Why a service could not be opened or a port created on it.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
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
}

/// Why a sample or a notification could not be sent, received or waited for.
#[derive(Debug, thiserror::Error)]
pub enum TransferError {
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
}

/// Any failure of this module, for callers that do several operations.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// A malformed run id.
    #[error(transparent)]
    RunId(#[from] RunIdError),
    /// A node could not be started.
    #[error(transparent)]
    Start(#[from] StartError),
    /// A service or port could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// A sample or notification could not be moved.
    #[error(transparent)]
    Transfer(#[from] TransferError),
    /// A run could not be cleaned up.
    #[error(transparent)]
    Cleanup(#[from] CleanupError),
}

impl ServiceError {
    /// The refusal, if this is a start refused because of the user's input.
    pub fn refusal(&self) -> Option<&StartRefusal> {
        match self {
            ServiceError::Start(e) => e.refusal(),
            _ => None,
        }
    }
}

/// The refusal to start in `error`, whichever of this module's types carries it (the error
/// itself, a [`StartError`] or a [`ServiceError`]); `None` for any other error.
pub fn refusal_in(error: &anyhow::Error) -> Option<&StartRefusal> {
    error
        .downcast_ref::<StartRefusal>()
        .or_else(|| error.downcast_ref::<StartError>()?.refusal())
        .or_else(|| error.downcast_ref::<ServiceError>()?.refusal())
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
