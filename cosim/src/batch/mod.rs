//! Many flights at once: one work queue that `cosim table`, `compare` and `campaign` fly
//! through ([`queue`]), the records each flight leaves ([`records`]) and their judgement
//! ([`judge`]), how the numbers are printed ([`format`]), the progress display
//! ([`progress`]), and the campaign worker ([`worker`]).

pub mod error;
pub mod format;
pub mod judge;
pub mod progress;
pub mod queue;
pub mod records;
pub mod worker;

pub use error::*;
pub use format::*;
pub use judge::*;
pub use queue::*;
pub use records::*;
