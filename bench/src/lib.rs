//! The bench crate's library: what its binaries share with the bench's tests. [`floor`] is
//! the campaign floor of `floor-bench` (a campaign's flights flown without IPC or files).

pub mod floor;
