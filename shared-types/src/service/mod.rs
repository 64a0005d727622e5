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
//! ([`StartRefusal::RunIdOfAnotherUser`]), and sweeps and cleanups touch this user's files
//! only.
//!
//! One process per node name and run: [`make_node`] refuses a second live `plant`,
//! `guidance` or `monitor` of a run ([`StartRefusal::NodeNameTaken`]); a dead one (killed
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

mod names;
pub use names::*;
mod error;
pub mod event_id;
pub mod qos;
pub use error::*;
mod run_id;
pub use run_id::*;
mod root;
pub use root::*;
mod config;
pub use config::*;
mod node;
pub use node::*;
mod sweep;
pub use sweep::*;
mod liveness;
pub use liveness::*;
mod cleanup;
pub use cleanup::*;
mod ports;
pub use ports::*;
mod transfer;
pub use transfer::*;

#[cfg(test)]
mod tests;
