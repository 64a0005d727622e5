//! One start of the best-achievable solve: from a profile, damped least-squares corrections
//! on the guidance's prediction to convergence ([`Pmpc::refine`]), then on the plant's own
//! tick ([`PlantReplay`]): the primary miss first, and once every primary condition is met,
//! the secondary miss with the primary conditions kept within their tolerances.

use nalgebra::DVector;
use shared_types::actuator::ActuatorLimits;
use shared_types::state::{MASS, State};

use super::order::MissOrder;
use super::replay::{PlantReplay, ReplayStart};
use crate::correction::{NC, NZ_MAX, SensitivityWorkspace, miss, sensitivity};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::least_squares::{LsProblem, LsWorkspace, solve_ls};
use crate::linearize::{LinearModel, linearize};
use crate::pmpc::Pmpc;
use crate::predict::{AxisModel, Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::scaling::Scaling;
use crate::settings::PmpcSettings;

/// Corrections on the guidance's prediction per start (each must lower the miss; it stops
/// earlier when none does).
pub const MAX_CORRECTIONS: u32 = 200;
/// Corrections judged on the plant's tick per start and phase (primary, then secondary).
pub const MAX_PLANT_CORRECTIONS: u32 = 40;
/// The solve's convergence tolerance, gate tolerances: it stops when no correction gains
/// more than this (or [`CONVERGENCE_RELATIVE`] of it) in the quantity it lowers (the primary
/// miss, or the secondary one).
pub const CONVERGENCE: f64 = 1e-3;
/// The solve's relative convergence tolerance: it also stops when a correction gains less
/// than this fraction of the quantity it lowers (a longitude that a thrust loss puts
/// 36 000 tolerances off creeps by a fraction of a tolerance per correction).
pub const CONVERGENCE_RELATIVE: f64 = 1e-6;
/// How much more a primary condition weighs than the secondary one while the secondary
/// miss is lowered (the step keeps the primary misses where they are).
const HOLD_WEIGHT: f64 = 1e3;
/// The dampings tried per correction: relative to the normal matrix's largest diagonal in
/// the primary phase, to the secondary row's in the secondary phase.
const DAMPINGS: [f64; 4] = [1e-9, 1e-6, 1e-3, 1e-1];
/// The fractions of a step tried, longest first.
const FRACTIONS: [f64; 3] = [1.0, 0.3, 0.1];
/// The ladder of secondary steps, longest first, as (index in [`DAMPINGS`], fraction of the
/// step's secondary part): the dampings (relative to the secondary row) grow first, then the
/// most damped step is shortened. Where the problem is near linear the least damped step
/// converges in a few corrections; far from the optimum the step that meets the secondary
/// condition in one go leaves the region where the primary conditions stay within their
/// tolerances, and less damped steps there are the ill-conditioned direction of the held
/// rows' near null space (node changes of alternating sign the rate-limited actuator does
/// not fly). Each step starts from the last step's rung, one longer when that one was
/// taken at the first try.
const SECONDARY_LADDER: [(usize, f64); 14] = [
    (0, 1.0),
    (1, 1.0),
    (2, 1.0),
    (3, 1.0),
    (3, 0.3),
    (3, 0.1),
    (3, 0.03),
    (3, 0.01),
    (3, 3e-3),
    (3, 1e-3),
    (3, 3e-4),
    (3, 1e-4),
    (3, 3e-5),
    (3, 1e-5),
];

/// What is known from the start on: the thrust scale, each axis's model and effectiveness,
/// the state and actuator positions at the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Known {
    /// Thrust scale from the start on.
    pub kt: f64,
    /// Effectiveness per axis.
    pub kc: [f64; 2],
    /// Each axis's model.
    pub axes: [AxisModel; 2],
    /// Where the plant is at the start.
    pub start: ReplayStart,
    /// The start time, s.
    pub t_s: f64,
}

/// The result of one start.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// `target - achieved` on the plant's tick (state order, SI/rad).
    pub miss: [f64; NC],
    /// The cut-off state on the plant's tick.
    pub xf: State,
    /// The profile.
    pub profile: ControlProfile,
    /// The start profile's miss on the plant's tick.
    pub open_loop: [f64; NC],
    /// Corrections made (prediction and plant's tick).
    pub corrections: u32,
    /// The last phase stopped because no correction gained more than [`CONVERGENCE`] (not
    /// at its correction limit).
    pub converged: bool,
}

/// Everything a start needs.
pub struct Search<'a> {
    /// The guidance's settings (finer substeps).
    pub settings: &'a PmpcSettings,
    /// The target.
    pub target: State,
    /// The plant.
    pub plant: &'a PlantReplay<'a>,
    /// The grid.
    pub grid: &'a LgGrid,
    /// The order.
    pub order: MissOrder,
    /// What is known.
    pub known: Known,
}

impl Search<'_> {
    /// The miss of `p` flown on the plant's tick from the start.
    pub fn plant_miss(&self, p: &ControlProfile) -> ([f64; NC], State) {
        let end = self.plant.fly(&self.known.start, p, None);
        (miss(&self.target, &end.x), end.x)
    }

    /// Solves from `start` (a profile over the horizon from the start time), keeping met
    /// conditions met in the prediction's corrections (`keep`) or not.
    pub fn solve(&self, start: &ControlProfile, keep: bool) -> Result<Solved, GuidanceError> {
        let k = &self.known;
        let mut g = Pmpc::new(self.settings.clone(), self.target, start.clone())?;
        g.set_known(k.kt, k.kc, k.axes, (k.t_s, k.start.position.into()));
        g.set_keep_met(keep);
        let open_loop = self.plant_miss(g.profile()).0;
        let (_, corrections) = g.refine(&k.start.x, MAX_CORRECTIONS)?;
        let model = g.model();
        let mut p = g.profile().clone();
        let mut plant = Polish::new(self, model)?;
        let (mut d, mut xf) = self.plant_miss(&p);
        let mut converged = true;
        let mut made = 0;
        for secondary in [false, true] {
            if secondary && !self.order.primary_met(&d) {
                break;
            }
            if !secondary && self.order.primary_met(&d) {
                continue;
            }
            let mut steps = 0;
            converged = false;
            while steps < MAX_PLANT_CORRECTIONS {
                let before = if secondary {
                    self.order.secondary_miss(&d)
                } else {
                    self.order.primary_miss(&d)
                };
                match plant.step(self, &p, &d, secondary)? {
                    Some((np, nd, nx, gain)) => {
                        p = np;
                        d = nd;
                        xf = nx;
                        steps += 1;
                        if gain <= CONVERGENCE.max(CONVERGENCE_RELATIVE * before) {
                            converged = true;
                            break;
                        }
                    }
                    None => {
                        converged = true;
                        break;
                    }
                }
            }
            made += steps;
        }
        Ok(Solved {
            miss: d,
            xf,
            profile: p,
            open_loop,
            corrections: corrections + made,
            converged,
        })
    }

    fn limits(&self) -> ([f64; 2], [f64; 2]) {
        let b: ActuatorLimits = self.settings.bounds;
        b.command_bounds(self.known.kc)
    }
}

/// The buffers of the corrections judged on the plant's tick.
struct Polish {
    model: PredictionModel,
    scaling: Scaling,
    pred: Prediction,
    lin: LinearModel,
    ws: SensitivityWorkspace,
    ls: LsWorkspace,
    /// The rung of [`SECONDARY_LADDER`] the next secondary step starts from.
    secondary_from: usize,
}

impl Polish {
    fn new(s: &Search, model: PredictionModel) -> Result<Polish, GuidanceError> {
        let n = s.grid.n;
        Ok(Polish {
            model,
            scaling: Scaling::at(&s.target),
            pred: Prediction::with_nodes(n),
            lin: LinearModel::with_nodes(n),
            ws: SensitivityWorkspace::with_nodes(n),
            ls: LsWorkspace::default(),
            secondary_from: 0,
        })
    }

    /// One correction of `p` (plant miss `d`): linearised on the prediction, judged on the
    /// plant's tick. The primary phase lowers the primary miss; the secondary phase lowers
    /// the secondary miss with every primary condition kept within its tolerance. Returns
    /// the new profile, its miss and cut-off state and the gain, or `None` when no
    /// correction gains.
    #[allow(clippy::type_complexity)]
    fn step(
        &mut self,
        s: &Search,
        p: &ControlProfile,
        d: &[f64; NC],
        secondary: bool,
    ) -> Result<Option<(ControlProfile, [f64; NC], State, f64)>, GuidanceError> {
        let steps = self.steps(s, p, d, secondary)?;
        let value = |dd: &[f64; NC]| {
            if secondary {
                s.order.secondary_miss(dd)
            } else {
                s.order.primary_miss(dd)
            }
        };
        let before = value(d);
        // The trials, longest step first: (damping index, fraction).
        let trials: Vec<(usize, f64)> = if secondary {
            SECONDARY_LADDER[self.secondary_from..].to_vec()
        } else {
            FRACTIONS
                .iter()
                .flat_map(|&f| (0..DAMPINGS.len()).map(move |k| (k, f)))
                .collect()
        };
        for (i, &(damping, fraction)) in trials.iter().enumerate() {
            let (base, part) = &steps[damping];
            let Some(c) = self.stepped(s, p, &(base + fraction * part)) else {
                continue;
            };
            let (nd, nx) = s.plant_miss(&c);
            if !nd.iter().all(|v| v.is_finite()) {
                continue;
            }
            if secondary && !s.order.primary_met(&nd) {
                continue;
            }
            let after = value(&nd);
            if after < before {
                if secondary {
                    // The next step starts from this rung of the ladder, one longer when
                    // this one was taken at the first try (Levenberg-Marquardt's rule).
                    let taken = self.secondary_from + i;
                    self.secondary_from = if i == 0 {
                        taken.saturating_sub(1)
                    } else {
                        taken
                    };
                }
                return Ok(Some((c, nd, nx, before - after)));
            }
        }
        Ok(None)
    }

    /// Per damping of [`DAMPINGS`], the least-squares step from `p` (plant miss `d`),
    /// linearised on the prediction, as `(base, part)`: the part that lowers the secondary
    /// miss and the rest. The secondary phase scales only that part (the primary misses are
    /// corrected in full each step); the primary phase scales the whole step (`base` zero).
    #[allow(clippy::type_complexity)]
    fn steps(
        &mut self,
        s: &Search,
        p: &ControlProfile,
        d: &[f64; NC],
        secondary: bool,
    ) -> Result<Vec<(DVector<f64>, DVector<f64>)>, GuidanceError> {
        let n = s.grid.n;
        let x0 = &s.known.start.x;
        predict(s.grid, &self.model, x0, p, &mut self.pred)?;
        let h = 0.5 * (p.tf_s - p.t0_s);
        linearize(&self.model, &self.pred, &self.scaling, h, &mut self.lin);
        sensitivity(s.grid, &self.lin, &mut self.ws)?;
        let sx = &self.scaling.sx;
        let tol = &s.order.tolerances;
        let dpsi: [f64; NC] = std::array::from_fn(|c| d[c] / sx[c]);
        let mut weight = [0.0; NC];
        for &c in &s.order.primary {
            weight[c] = sx[c] / tol[c] * if secondary { HOLD_WEIGHT } else { 1.0 };
        }
        if secondary {
            for &c in &s.order.secondary {
                weight[c] = sx[c] / tol[c];
            }
        }
        let nz = 2 * n + usize::from(s.settings.correction.free_tf);
        let mut free = [false; NZ_MAX];
        for (j, f) in free.iter_mut().enumerate().take(nz) {
            *f = if j < 2 * n {
                s.known.axes[j % 2].follows()
            } else {
                true
            };
        }
        // In the secondary phase the normal matrix's largest diagonal is a held primary
        // row's, HOLD_WEIGHT^2 times the secondary row's: a damping relative to it would damp
        // the secondary row's own direction (weak once the primaries are held) into steps
        // that crawl. There the dampings are relative to the secondary row.
        let relative = if secondary {
            HOLD_WEIGHT * HOLD_WEIGHT
        } else {
            1.0
        };
        let mut held = dpsi;
        if secondary {
            for &c in &s.order.secondary {
                held[c] = 0.0;
            }
        }
        let mut steps: Vec<(DVector<f64>, DVector<f64>)> = Vec::with_capacity(DAMPINGS.len());
        for damping in DAMPINGS {
            let solve = |dpsi: &[f64; NC], ls: &mut LsWorkspace| {
                let mut z = DVector::zeros(nz);
                solve_ls(
                    &LsProblem {
                        g: &self.ws.g,
                        dpsi,
                        row_weight: &weight,
                        free: &free[..nz],
                        damping: damping / relative,
                    },
                    ls,
                    &mut z,
                )
                .map(|()| z)
            };
            let full = solve(&dpsi, &mut self.ls)?;
            let base = if secondary {
                solve(&held, &mut self.ls)?
            } else {
                DVector::zeros(nz)
            };
            let part = full - &base;
            steps.push((base, part));
        }
        Ok(steps)
    }

    /// `p` moved by the step `z` (node values clamped to the command bounds, the cut-off
    /// change to its limit and before burnout), or `None` when that is no valid profile.
    fn stepped(&self, s: &Search, p: &ControlProfile, z: &DVector<f64>) -> Option<ControlProfile> {
        let n = s.grid.n;
        let (lo, hi) = s.limits();
        let x0 = &s.known.start.x;
        let burnout = p.t0_s + 0.999 * s.settings.vehicle.time_to_burnout_s(x0[MASS], s.known.kt);
        let mut c = p.clone();
        for k in 0..n {
            for a in 0..2 {
                c.u[k][a] = (c.u[k][a] + z[2 * k + a]).clamp(lo[a], hi[a]);
            }
        }
        if z.len() > 2 * n {
            let dtf =
                (z[2 * n] * self.lin.t_ref_s).clamp(-s.settings.max_dtf_s, s.settings.max_dtf_s);
            c.tf_s = (c.tf_s + dtf).min(burnout);
        }
        (c.is_valid() && c.tf_s > c.t0_s + 1e-3).then_some(c)
    }
}
