//! The exit statuses of `cosim` (README "Failure behaviour").

/// Exit status for bad input.
pub const USAGE: u8 = 2;
/// Exit status after SIGINT/SIGTERM.
pub const INTERRUPTED: u8 = 130;
/// Exit status of a flight that reached its cut-off while a peer (guidance or monitor) died
/// on the way: the plant's files are complete, the peer's may not be (see `cosim.json`).
pub const PEER_DIED: u8 = 4;
