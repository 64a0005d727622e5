//! Value parsers of the flags: each error says what is allowed (clap adds the flag).

use super::{MAX_JOBS, Peer};
use shared_types::cli::parse_clock;
use shared_types::scenario::ActuatorFault;
use shared_types::scenario::ClockMode;
use shared_types::scenario::ranges::{self, IntRange, RealRange};
use shared_types::service::{RunId, RunIdError, validate_run_id};
use shared_types::wait::WakeMode;
use std::ops::Bound::{Excluded, Included};

/// Why a flag's value was refused; the message names what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum ValueError {
    /// `--restart` named neither peer.
    #[error("expected guidance or monitor, got {0:?}")]
    Peer(String),
    /// An integer flag that is not an integer.
    #[error("not an integer: allowed {0}")]
    NotInteger(String),
    /// An integer flag outside its range.
    #[error("{value} is out of range: allowed {allowed}")]
    IntOutOfRange {
        /// The value given.
        value: i128,
        /// The range allowed.
        allowed: String,
    },
    /// A real flag that is not a number.
    #[error("not a number: allowed {0}")]
    NotNumber(String),
    /// A real flag that is infinite or NaN.
    #[error("must be a finite number: allowed {0}")]
    NotFinite(String),
    /// A real flag outside its range.
    #[error("{value} is out of range: allowed {allowed}")]
    RealOutOfRange {
        /// The value given.
        value: f64,
        /// The range allowed, with its unit.
        allowed: String,
    },
    /// `--clock` is neither clock.
    #[error("allowed lockstep or realtime")]
    Clock,
    /// `--wake` is neither wake-up.
    #[error("allowed busy or event")]
    Wake,
    /// `--deadline-ticks` outside the tick range (it is also bounded by the guidance period).
    #[error("{0}, and at most the guidance period G")]
    Deadline(Box<ValueError>),
    /// `--fault` is no fault.
    #[error("allowed none, float, lock, hard-over-max or hard-over-min")]
    Fault,
    /// `--run-id` is not a valid run id.
    #[error(transparent)]
    RunId(#[from] RunIdError),
}

/// Parses `guidance` or `monitor`.
pub(super) fn parse_restart(s: &str) -> Result<Peer, ValueError> {
    match s {
        "guidance" => Ok(Peer::Guidance),
        "monitor" => Ok(Peer::Monitor),
        _ => Err(ValueError::Peer(s.to_owned())),
    }
}

/// An integer flag in a shared scenario range ([`ranges`]), so the flag and its key allow
/// the same values.
fn int_in(s: &str, r: IntRange) -> Result<u64, ValueError> {
    let allowed = r.describe();
    let v: i128 = s
        .trim()
        .parse()
        .map_err(|_| ValueError::NotInteger(allowed.clone()))?;
    match u64::try_from(v) {
        Ok(u) if r.contains(u) => Ok(u),
        _ => Err(ValueError::IntOutOfRange { value: v, allowed }),
    }
}

/// A real flag in a range; `unit` follows the range in messages (` s`, or empty).
fn real_in(s: &str, r: RealRange, unit: &str) -> Result<f64, ValueError> {
    let allowed = format!("{}{unit}", r.describe());
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| ValueError::NotNumber(allowed.clone()))?;
    if !v.is_finite() {
        Err(ValueError::NotFinite(allowed))
    } else if r.contains(v) {
        Ok(v)
    } else {
        Err(ValueError::RealOutOfRange { value: v, allowed })
    }
}

pub(super) fn parse_clock_flag(s: &str) -> Result<ClockMode, ValueError> {
    parse_clock(s).map_err(|_| ValueError::Clock)
}

pub(super) fn parse_wake(s: &str) -> Result<WakeMode, ValueError> {
    s.parse().map_err(|_| ValueError::Wake)
}

pub(super) fn parse_rate_hz(s: &str) -> Result<u32, ValueError> {
    int_in(s, ranges::RATE_HZ).map(|v| v as u32)
}

pub(super) fn parse_period_ticks(s: &str) -> Result<u32, ValueError> {
    int_in(s, ranges::PERIOD_TICKS).map(|v| v as u32)
}

pub(super) fn parse_deadline_ticks(s: &str) -> Result<u32, ValueError> {
    int_in(s, ranges::PERIOD_TICKS)
        .map(|v| v as u32)
        .map_err(|e| ValueError::Deadline(Box::new(e)))
}

pub(super) fn parse_nodes(s: &str) -> Result<usize, ValueError> {
    int_in(s, ranges::NODES).map(|n| n as usize)
}

pub(super) fn parse_jobs(s: &str) -> Result<usize, ValueError> {
    int_in(
        s,
        IntRange {
            lo: 1,
            hi: MAX_JOBS as u64,
        },
    )
    .map(|n| n as usize)
}

pub(super) fn parse_kt(s: &str) -> Result<f64, ValueError> {
    real_in(s, ranges::K_T, "")
}

pub(super) fn parse_kc(s: &str) -> Result<f64, ValueError> {
    real_in(s, ranges::KC, "")
}

pub(super) fn parse_start_s(s: &str) -> Result<f64, ValueError> {
    real_in(s, ranges::START_S, " s")
}

pub(super) fn parse_timeout_s(s: &str) -> Result<f64, ValueError> {
    real_in(
        s,
        RealRange {
            lo: Excluded(0.0),
            hi: Included(3600.0),
        },
        " s",
    )
}

pub(super) fn parse_fault(s: &str) -> Result<ActuatorFault, ValueError> {
    match s {
        "none" => Ok(ActuatorFault::None),
        "float" => Ok(ActuatorFault::Float),
        "lock" => Ok(ActuatorFault::LockInPlace),
        "hard-over-max" => Ok(ActuatorFault::HardOverMax),
        "hard-over-min" => Ok(ActuatorFault::HardOverMin),
        _ => Err(ValueError::Fault),
    }
}

pub(super) fn parse_run_id(s: &str) -> Result<RunId, ValueError> {
    Ok(validate_run_id(s)?)
}
