//! The typed errors of the guidance library.

use crate::gauss::GaussError;

/// Why a guidance computation could not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    /// The node count is outside the supported range.
    #[error(transparent)]
    Gauss(#[from] GaussError),
    /// An input or intermediate value was NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
    /// The horizon is empty or reversed.
    #[error("empty or reversed horizon: t0 = {t0_s} s, tf = {tf_s} s")]
    BadHorizon {
        /// Horizon start, s.
        t0_s: f64,
        /// Horizon end (cut-off), s.
        tf_s: f64,
    },
    /// The linear system of the correction is singular to working precision.
    #[error("the correction's linear system is singular ({what})")]
    Singular {
        /// Which factorisation failed.
        what: &'static str,
    },
    /// The QP solver ended with a status other than Solved/AlmostSolved.
    #[error("QP solver status {status}")]
    QpStatus {
        /// Clarabel's status, as text.
        status: String,
        /// Whether the status was the time limit.
        time_limit: bool,
    },
    /// The QP could not be set up.
    #[error("QP setup failed: {0}")]
    QpSetup(String),
    /// The step made the predicted primary miss worse.
    #[error("the correction makes the predicted miss worse ({before:.3e} -> {after:.3e}, scaled)")]
    MissGrew {
        /// Scaled primary miss norm before.
        before: f64,
        /// Scaled primary miss norm after the best step tried.
        after: f64,
    },
    /// The reference generator did not converge.
    #[error(
        "the reference did not converge in {iterations} corrections (last scaled miss {miss:.3e})"
    )]
    NoConvergence {
        /// Corrections made.
        iterations: usize,
        /// Last scaled miss norm.
        miss: f64,
    },
    /// What the request needs is outside what the solve can represent.
    #[error("not supported: {what}")]
    Unsupported {
        /// What, and the way around it.
        what: &'static str,
    },
}
