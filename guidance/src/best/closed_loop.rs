//! A closed-loop candidate of the best-achievable solve: the guidance's own QP law flown from
//! the solve's start on the plant's replayed tick, with the truth known (thrust scale,
//! effectiveness, each axis's model) and many corrections per cycle.
//!
//! Why: the solve's open-loop starts are polished by local steps, and where the longitude
//! needs the vehicle to run along an actuator bound (a thrust excess late in the burn) those
//! steps crawl: from a kT 1.15 change at 30 s the open-loop polish stopped at -0.0744 deg
//! while the QP law with twelve corrections per cycle, flown from the same state, ended at
//! -0.0081 deg. A flight flown on the plant's tick is achievable by definition, so it is a
//! candidate as it stands, and its flown angles are one more start for the polish.

use shared_types::state::Control;

use super::flight::{FlownFlight, FlownTick};
use super::flown_profile;
use super::replay::ReplayStart;
use super::search::{Search, Solved};
use crate::correction::miss;
use crate::error::GuidanceError;
use crate::pmpc::{Measurement, Pmpc};
use crate::profile::ControlProfile;
use crate::settings::{PmpcSettings, pursuit_corrections};
use shared_types::messages::GuidanceMode;

/// The closed-loop candidate's pace, corrections per second of flight, primary and
/// secondary alike (12 a cycle at the 10 Hz guidance; measured from a kT 1.15 change at
/// 30 s, QP mode, 1 / 3 / 6 / 12 corrections a cycle ended at -0.0769 / -0.0278 / -0.0143 /
/// -0.0081 deg). A constant, not the flight's setting: the bound must not depend on how
/// the guidance it judges was tuned.
pub const CORRECTIONS_PER_S: f64 = 120.0;

/// The closed-loop candidate's corrections per cycle of `period_ticks` plant ticks.
pub fn corrections_per_cycle(settings: &PmpcSettings, period_ticks: u32) -> u32 {
    pursuit_corrections(CORRECTIONS_PER_S, f64::from(period_ticks) * settings.tick_s)
}

/// The corrections the candidate makes at its pace, in all: then it flies on at one a cycle.
/// Where a longitude out of reach still creeps by a tolerance a step (kT 0.55: +3.16 deg),
/// the pursuit never stalls and a long burn made 11 000 corrections at 12 a cycle, 16 s of
/// solve for a gain of 0.008 deg; the cases where the pace matters (a thrust excess) need a
/// few hundred (337 from a kT 1.15 change at 30 s).
pub const MAX_PACED_CORRECTIONS: u32 = 2000;

/// A flight that gives up: no cut-off after this many cycles.
const MAX_CYCLES: u32 = 100_000;

/// The closed-loop flight from the search's start, `period_ticks` plant ticks per guidance
/// cycle, starting from profile `start`, with the flights' guidance `settings` (their
/// prediction, not the solve's finer one: the plant's tick judges the flight anyway): its
/// terminal miss and state on the plant's tick (as a [`Solved`] whose profile is its flown
/// command profile, the flown angles over the effectiveness at the nodes) and that flight,
/// tick by tick at the cycles' states.
pub fn fly(
    search: &Search,
    settings: &PmpcSettings,
    start: &ControlProfile,
    period_ticks: u32,
) -> Result<(Solved, FlownFlight), GuidanceError> {
    let k = &search.known;
    let mut settings = settings.clone();
    settings.mode = GuidanceMode::Qp;
    let n = corrections_per_cycle(&settings, period_ticks);
    settings.max_corrections = n;
    settings.secondary_corrections = n;
    let mut g = Pmpc::new(settings, search.target, start.clone())?;
    g.set_known(k.kt, k.kc, k.axes, (k.t_s, k.start.position.into()));
    let plant = search.plant;
    let mut at: ReplayStart = k.start;
    let mut ticks = Vec::new();
    let mut corrections = 0;
    for _ in 0..MAX_CYCLES {
        let t_s = plant.time_of(at.tick);
        let u: Control = at.position.into();
        ticks.push(FlownTick { t_s, x: at.x, u });
        let m = Measurement {
            t_s,
            x: at.x,
            accel_sensed: nalgebra::Vector3::zeros(),
            u_flown: u,
        };
        // A cycle that fails keeps the profile it had, as the flights' fallback does.
        if let Ok(outcome) = g.cycle(&m) {
            corrections += outcome.corrections;
        }
        if corrections >= MAX_PACED_CORRECTIONS {
            g.set_corrections(1, 1);
        }
        let end = plant.fly(&at, g.profile(), Some(at.tick + u64::from(period_ticks)));
        if end.cut_off {
            ticks.push(FlownTick {
                t_s: end.t_s,
                x: end.x,
                u: end.position.into(),
            });
            let flight = FlownFlight { ticks };
            let d = miss(&search.target, &end.x);
            let t0 = k.t_s;
            let profile = flown_profile(search.grid, &flight, k.kc, t0, end.t_s.max(t0 + 1e-3));
            return Ok((
                Solved {
                    miss: d,
                    xf: end.x,
                    profile,
                    open_loop: d,
                    corrections,
                    converged: true,
                },
                flight,
            ));
        }
        at = end.next_start();
    }
    Err(GuidanceError::NonFinite {
        what: "closed-loop candidate (no cut-off)",
    })
}
