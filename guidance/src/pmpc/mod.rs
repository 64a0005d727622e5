//! The PMPC guidance cycle (paper Sec. 3.3, Fig. 1; docs/math.md §4): estimate, re-map,
//! predict, gate, linearise, correct, check, update.

use crate::timing::Instant;

use nalgebra::{DVector, Vector3};
use shared_types::actuator::{ActuatorModel, MAX_EFFECTIVENESS, MIN_EFFECTIVENESS};
use shared_types::messages::{CycleStatus, FallbackReason};
use shared_types::state::{Control, MASS, State};

use crate::bound_checks::{BoundChecks, CommandLimits, excess, secondary_crosses};
use crate::correction::{
    CorrectionSpec, MAX_PINS, NC, NZ_MAX, Pins, SensitivityWorkspace, miss, sensitivity,
    solve_condensed_into, solve_pinned_into,
};
use crate::error::GuidanceError;
use crate::fault_detect::{Detection, FaultDetector};
use crate::gauss::LgGrid;
use crate::least_squares::{LsProblem, LsWorkspace, solve_ls};
use crate::linearize::{LinearModel, linearize};
use crate::predict::{ActuatorStart, AxisModel, Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::qp::{QpBounds, QpEnds, QpProblem, QpSolverSettings, QpWorkspace};
use crate::scaling::Scaling;
use crate::settings::PmpcSettings;

mod outcome;
pub use outcome::*;
mod setup;
pub use setup::*;
mod cycle;
mod estimate;
mod flown;
use flown::FlownCommands;
mod gate;
// The QP's tests check the fallback reason a QP failure reports.
#[cfg(test)]
pub(crate) use cycle::fallback_reason;
mod degraded;
use degraded::*;
mod bounds;
mod candidate;
mod correct;

#[cfg(test)]
mod tests;
