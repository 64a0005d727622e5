//! The scenario: everything a flight needs, read from TOML and validated once on load.
//!
//! Every section and key is optional, each independently; a missing one takes the paper's
//! nominal mission value, so an empty file is the nominal Titan II case. The exceptions are
//! the keys a chosen `kind` needs and has no natural value for (`kc` of a `"loe"` fault,
//! `tf_s` of a `"constant"` guess). Unknown keys are errors, and so is a key of another
//! `kind` than the one chosen (`kc` with `kind = "none"`).

use std::ops::Bound::{self, Excluded, Included, Unbounded};
use std::path::Path;

use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize};

use crate::messages::GuidanceMode;
use crate::state::{Condition, Control, StateDeg};
use crate::vehicle::Vehicle;
use ranges::{IntRange, RealRange, fmt_num};

pub mod ranges;

mod sections;
pub use sections::*;
mod states;
pub use states::*;
mod tables;
use tables::*;
mod error;
pub use error::*;
mod checks;
use checks::*;
mod explain;
mod validate;
use explain::explain;

#[cfg(test)]
mod tests;
