//! The verdict of a guided flight from its terminal errors and records: which conditions it
//! missed and why.

use serde::Serialize;
use shared_types::actuator::MIN_EFFECTIVENESS;
use shared_types::dynamics::to_cartesian;
use shared_types::records::BestRecord;
use shared_types::scenario::{ActuatorFault, Scenario};
use shared_types::state::{Condition, StateDeg, TerminalErrors};
use shared_types::verdict::{ConditionOutcome, Priority, judge};

use super::format::sig;
use super::pursuit::pursuit_end;
use super::records::{FlightData, ReadError, read_run};
use super::runner::FlightRun;

/// The verdict of a guided flight, written as its name (`met`, `primary met`, `missed`,
/// `failed`) in tables, CSV and JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Verdict {
    /// Every primary and secondary condition within tolerance.
    #[serde(rename = "met")]
    Met,
    /// Every primary condition within tolerance, a secondary one missed.
    #[serde(rename = "primary met")]
    PrimaryMet,
    /// A primary condition missed.
    #[serde(rename = "missed")]
    Missed,
    /// The flight did not complete (no terminal state to judge).
    #[serde(rename = "failed")]
    Failed,
}

impl Verdict {
    /// Every verdict, in the order reports count them.
    pub const ALL: [Verdict; 4] = [
        Verdict::Met,
        Verdict::PrimaryMet,
        Verdict::Missed,
        Verdict::Failed,
    ];

    /// The name written in tables, CSV and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Met => "met",
            Verdict::PrimaryMet => "primary met",
            Verdict::Missed => "missed",
            Verdict::Failed => "failed",
        }
    }

    /// Parses a name written by [`Verdict::name`].
    pub fn from_name(s: &str) -> Option<Verdict> {
        Verdict::ALL.into_iter().find(|v| v.name() == s)
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A guided flight's verdict: `met` (every primary and secondary condition within
/// tolerance), `primary met` (a secondary one missed) or `missed` (a primary one missed).
#[derive(Debug, Clone, Serialize)]
pub struct Judgement {
    /// [`Verdict::Met`], [`Verdict::PrimaryMet`] or [`Verdict::Missed`].
    pub verdict: Verdict,
    /// The conditions not met, with their miss, tolerance and reason.
    pub unmet: Vec<ConditionOutcome>,
    /// Why the flight missed a primary condition, when its records show it (see
    /// [`bound_limited_reason`]).
    pub flight_reason: Option<String>,
}

/// The names of the unmet conditions, `;`-separated (empty without a judgement): the CSV
/// `unmet` cell.
pub fn unmet_names(j: Option<&Judgement>) -> String {
    j.map_or(String::new(), |j| {
        j.unmet
            .iter()
            .map(|o| o.condition.name())
            .collect::<Vec<_>>()
            .join(";")
    })
}

/// Judges a guided flight with [`judge`].
pub fn judgement(s: &Scenario, e: &TerminalErrors) -> Judgement {
    let unmet: Vec<ConditionOutcome> = judge(s, e).into_iter().filter(|o| !o.met).collect();
    let verdict = if unmet.is_empty() {
        Verdict::Met
    } else if unmet.iter().all(|o| o.priority != Priority::Primary) {
        Verdict::PrimaryMet
    } else {
        Verdict::Missed
    };
    Judgement {
        verdict,
        unmet,
        flight_reason: None,
    }
}

/// Where a best-achievable solve started, for a sentence: `this flight's state at t = 20.0 s`
/// (its own state, `guidance best --flight`), or `the reference state at t = 20.0 s` (the
/// state reached by flying the reference open loop until then).
fn best_from(b: &BestRecord) -> String {
    let what = if b.start == "this flight's state" {
        "this flight's state"
    } else {
        "the reference state"
    };
    format!("{what} at t = {:.1} s", b.from_s)
}

/// The reason of one missed condition from the best-achievable solve: the flight's miss and
/// the best any guidance reaches, `gamma -0.2120 deg; best achievable after a float of alpha
/// at t = 20.0 s: -0.2020 deg`, and whether that meets the condition (reachable: the
/// guidance fell short) or not (out of reach for any guidance).
pub fn best_reason(
    o: &ConditionOutcome,
    s: &Scenario,
    e: &TerminalErrors,
    b: &BestRecord,
) -> String {
    let c = b.errors.of(o.condition);
    let u = unit(o.condition);
    let verdict = if c.abs() <= o.tolerance {
        format!(
            "reachable: the best from {} meets it; the guidance fell short",
            best_from(b)
        )
    } else {
        "out of reach for any guidance".to_string()
    };
    format!(
        "{} {} {u}; best achievable after {}: {} {u} ({verdict}; primary miss {} vs best {} gate tolerances)",
        o.condition,
        sig(o.miss),
        b.after,
        sig(c),
        sig(shared_types::verdict::primary_miss(s, e).abs()).trim_start_matches('+'),
        sig(b.primary_miss.abs()).trim_start_matches('+')
    )
}

/// The reason of a flight's primary miss from the best-achievable solve: the flight's primary
/// miss and the best one, in gate tolerances, and whether the best meets every primary
/// condition (then the miss was the guidance's, not the perturbation's); with the solve from
/// the reference state beside it when the record has one.
pub fn best_flight_reason(s: &Scenario, e: &TerminalErrors, b: &BestRecord) -> String {
    let t = &s.guidance.tolerances;
    let best_meets = s
        .primary()
        .iter()
        .all(|&c| b.errors.of(c).abs() <= t.si(c) * report_scale(c));
    let reference = b
        .had_it_flown_the_reference
        .as_ref()
        .map(|r| {
            format!(
                "; had it flown the reference until t = {:.1} s: {} gate tolerances",
                r.from_s,
                sig(r.primary_miss.abs()).trim_start_matches('+')
            )
        })
        .unwrap_or_default();
    format!(
        "best achievable after {}: primary miss {} gate tolerances against the flight's {} ({}){reference}",
        b.after,
        sig(b.primary_miss.abs()).trim_start_matches('+'),
        sig(shared_types::verdict::primary_miss(s, e).abs()).trim_start_matches('+'),
        if best_meets {
            format!(
                "reachable: the best from {} meets every primary condition; the guidance fell short",
                best_from(b)
            )
        } else {
            "out of reach for any guidance within the actuator bounds".to_string()
        }
    )
}

/// Whether a flight's missed secondary condition `o` ended short of the best achievable
/// `b` by more than a tolerance and 3 % of the best's miss: then its line says how the
/// guidance's pursuit ended ([`super::pursuit::PursuitEnd::sentence`]).
fn short_of_best(o: &ConditionOutcome, b: &BestRecord) -> bool {
    let best = b.errors.of(o.condition).abs();
    o.priority == Priority::Secondary
        && o.miss.abs() > best + o.tolerance
        && o.miss.abs() > 1.03 * best
}

/// SI/rad to report units of a condition (deg for the angles).
fn report_scale(c: Condition) -> f64 {
    match c {
        Condition::H | Condition::V => 1.0,
        _ => 180.0 / std::f64::consts::PI,
    }
}

/// Judges a guided flight from its records: [`judgement`], each missed condition's reason
/// from the best-achievable solve when the run folder has one ([`best_reason`]); without
/// it, for a primary miss in QP mode, [`bound_limited_reason`].
pub fn flight_judgement(d: &FlightData, mode: &str) -> Option<Judgement> {
    let mut j = judgement(&d.scenario, d.errors.as_ref()?);
    if let Some(b) = &d.best {
        let e = d.errors.as_ref()?;
        let pursuit = pursuit_end(&d.pursuit, &d.scenario, b.from_s);
        for o in j.unmet.iter_mut() {
            // The physics reason (overflight with less thrust) stays, after the numbers.
            let physics = o.reason.take().filter(|r| r.contains("docs/math.md"));
            let mut r = best_reason(o, &d.scenario, e, b);
            if let Some(p) = pursuit.filter(|_| short_of_best(o, b)) {
                r = format!("{r}; {}", p.sentence(&d.scenario));
            }
            o.reason = Some(match physics {
                Some(p) => format!("{r}; {p}"),
                None => r,
            });
        }
        if j.verdict == Verdict::Missed {
            j.flight_reason = Some(best_flight_reason(&d.scenario, e, b));
        }
        return Some(j);
    }
    if j.verdict == Verdict::Missed && mode == "qp" {
        j.flight_reason = bound_limited_reason(d);
    }
    if j.verdict == Verdict::PrimaryMet && mode == "linear" {
        if let Some(r) = pinned_secondary_reason(d) {
            for o in j
                .unmet
                .iter_mut()
                .filter(|o| o.priority == Priority::Secondary)
            {
                // The physics reason (overflight with less thrust) stands; otherwise the
                // records say the bounds shaped the pursuit.
                let physics = o
                    .reason
                    .as_deref()
                    .is_some_and(|r| r.contains("docs/math.md"));
                if !physics {
                    o.reason = Some(r.clone());
                }
            }
        }
    }
    Some(j)
}

/// The reason of a linear flight's secondary miss when its secondary steps ran into the
/// actuator bounds: more than a tenth of its cycles pinned a command value at a bound or a
/// change at the rate limit (`commands.csv` `secondary_pins`). The linear correction has no
/// inequality constraints; its secondary step is kept inside the bounds and the rate by
/// pinning the values that would cross (an active-set step, `guidance::bound_checks`),
/// which the nonlinear check refuses where the linear model departs from the bounded,
/// rate-limited actuator.
pub fn pinned_secondary_reason(d: &FlightData) -> Option<String> {
    let c = &d.commands;
    let pinned = c.cycles_pinned?;
    if c.cycles == 0 || 10 * pinned <= c.cycles {
        return None;
    }
    Some(format!(
        "bound-limited in linear mode: {pinned} of {} cycles had to pin the secondary step \
         inside an actuator bound (or where the estimated effectiveness saturates the flown \
         angle) or its rate limit; the linear correction has no inequality constraints, and its pinned steps, \
         whose effect near the bounds its linear model (no bounds, no rate limit) mispredicts, \
         fell short before the pursuit stopped; the QP mode, which carries the bounds and the \
         rate limit, is the comparison",
        c.cycles
    ))
}

/// The reason of a QP flight's primary miss when the actuator bounds shaped most of it: more
/// than half of its cycles commanded a node on a bound. The QP solved every correction inside
/// the bounds (its slack takes what they rule out), so the conditions were out of reach of
/// any command inside them; with a loss of effectiveness `kc < 1` the bound also caps what is
/// flown at `kc` times it.
pub fn bound_limited_reason(d: &FlightData) -> Option<String> {
    let c = &d.commands;
    let at = c.cycles_at_bounds?;
    if c.cycles == 0 || 2 * at <= c.cycles {
        return None;
    }
    let a = &d.scenario.actuator;
    let bound = a.alpha_max_deg.max(-a.alpha_min_deg);
    let kc = match d.scenario.perturbation.alpha_fault {
        ActuatorFault::Loe { kc } => kc,
        _ => 1.0,
    };
    let flown = if kc < MIN_EFFECTIVENESS {
        // The QP bounds the deflection kc_est u, and kc_est stops at MIN_EFFECTIVENESS: the
        // widest command, the command range's end, then flies kc times it.
        let range = bound / MIN_EFFECTIVENESS;
        format!(
            "; with effectiveness kc = {kc} the widest command, the command range's end {range} \
             deg (the alpha bound over the least effectiveness the guidance estimates, \
             {MIN_EFFECTIVENESS}), flies only {:.1} deg",
            kc * range
        )
    } else {
        String::new()
    };
    Some(format!(
        "bound-limited: {at} of {} cycles commanded a node on an actuator bound and no \
         correction inside the bounds met the primary conditions{flown}; infeasible for this \
         vehicle within its actuator bounds (the linear mode, which may command beyond them, is \
         the comparison)",
        c.cycles
    ))
}

/// A PEG flight against the conditions PEG itself aims at (`guidance::peg::target`): cut-off
/// radius, speed and flight-path angle, and the orbit plane, downrange free. UPFG's target
/// fixes no latitude or heading of its own: the plane is met at whatever downrange point
/// the burn ends, so latitude and heading follow from where it ends. A PEG flight is judged
/// by the same gate as every guided flight ([`judgement`], which they may miss); these are
/// reported beside that verdict, not instead of it.
#[derive(Debug, Clone, Serialize)]
pub struct PegTargets {
    /// Angle between the cut-off orbit plane and the target's, deg.
    pub plane_deg: f64,
    /// The plane's tolerance, deg: the gate's heading tolerance (a flight that meets
    /// latitude and heading within the gate at the target longitude is in the target plane
    /// to about that angle).
    pub plane_tolerance_deg: f64,
    /// h, V, gamma within the gate's tolerances and the plane within its tolerance.
    pub met: bool,
    /// Which of `h`, `V`, `gamma`, `plane` are not met.
    pub unmet: Vec<&'static str>,
}

/// The angle between the orbit planes of two states (position and velocity in the
/// non-rotating frame of the equations of motion), rad; by atan2, accurate for small angles.
pub fn plane_angle_rad(a: &StateDeg, b: &StateDeg) -> f64 {
    let (ra, va) = to_cartesian(&a.to_state());
    let (rb, vb) = to_cartesian(&b.to_state());
    let (na, nb) = (ra.cross(&va), rb.cross(&vb));
    na.cross(&nb).norm().atan2(na.dot(&nb))
}

/// Judges a flight's cut-off `state` against PEG's own conditions for `target`: h, V and
/// gamma by the gate of `s`, the plane by the gate's heading tolerance.
pub fn peg_targets(s: &Scenario, state: &StateDeg, target: &StateDeg) -> PegTargets {
    let t = &s.guidance.tolerances;
    let plane_deg = plane_angle_rad(state, target).to_degrees();
    let mut unmet = Vec::new();
    for (name, miss, tol) in [
        ("h", state.h_m - target.h_m, t.h_m),
        ("V", state.v_mps - target.v_mps, t.v_mps),
        ("gamma", state.gamma_deg - target.gamma_deg, t.gamma_deg),
        ("plane", plane_deg, t.chi_deg),
    ] {
        // A NaN miss is not met.
        let met = miss.abs() <= tol;
        if !met {
            unmet.push(name);
        }
    }
    PegTargets {
        plane_deg,
        plane_tolerance_deg: t.chi_deg,
        met: unmet.is_empty(),
        unmet,
    }
}

/// A flight's records read back ([`read_run`]) and judged as its mode is.
pub struct Judged {
    /// Its records, or why they could not be read.
    pub data: Result<FlightData, ReadError>,
    /// The gate's verdict ([`flight_judgement`]): guided flights only.
    pub judgement: Option<Judgement>,
    /// PEG's own conditions ([`flight_peg_targets`]): PEG flights only.
    pub peg: Option<PegTargets>,
}

/// Reads `run`'s records (with `ticks.csv` when `with_ticks`) and judges them: every mode but
/// `unguided` by the gate, `peg` also by its own conditions.
pub fn read_judged(run: Option<&FlightRun>, mode: &str, with_ticks: bool) -> Judged {
    let data = read_run(run, with_ticks);
    let ok = data.as_ref().ok();
    let judgement = ok
        .filter(|_| mode != "unguided")
        .and_then(|d| flight_judgement(d, mode));
    let peg = ok.filter(|_| mode == "peg").and_then(flight_peg_targets);
    Judged {
        data,
        judgement,
        peg,
    }
}

/// The next flight of `runs`, flown in `mode` (`None`: not flown), read back and judged
/// without `ticks.csv` ([`read_judged`]): how the tables take their flights back, one per
/// case and mode in the order they were flown.
pub fn next_judged(
    runs: &mut impl Iterator<Item = Option<FlightRun>>,
    mode: &str,
) -> (Option<FlightRun>, Judged) {
    let run = runs.next().flatten();
    let judged = read_judged(run.as_ref(), mode, false);
    (run, judged)
}

/// [`peg_targets`] of a flight's records: its cut-off state against the target of its
/// cycle reports (`summary.json`); `None` without either.
pub fn flight_peg_targets(d: &FlightData) -> Option<PegTargets> {
    let t = &d.summary.terminal;
    Some(peg_targets(
        &d.scenario,
        t.state.as_ref()?,
        t.target.as_ref()?,
    ))
}

/// PEG's own conditions on one line: `PEG's own conditions (h, V, gamma, plane): met, plane
/// 2.1e-7 deg (tolerance 1e-4 deg)`.
pub fn peg_targets_line(p: &PegTargets) -> String {
    format!(
        "PEG's own conditions (h, V, gamma, plane): {}, plane {} deg (tolerance {} deg)",
        if p.met {
            "met".to_string()
        } else {
            format!("missed {}", p.unmet.join(", "))
        },
        sig(p.plane_deg).trim_start_matches('+'),
        p.plane_tolerance_deg
    )
}

/// How many of the PEG flights `peg` met PEG's own conditions, as a summary line ends:
/// `PEG's own conditions (h, V, gamma, plane) met in 3`.
pub fn peg_met_count<'a>(peg: impl IntoIterator<Item = Option<&'a PegTargets>>) -> String {
    let met = peg.into_iter().flatten().filter(|p| p.met).count();
    format!("PEG's own conditions (h, V, gamma, plane) met in {met}")
}

/// The report unit of a condition.
pub fn unit(condition: Condition) -> &'static str {
    match condition {
        Condition::H => "m",
        Condition::V => "m/s",
        Condition::Lon | Condition::Lat | Condition::Gamma | Condition::Chi => "deg",
    }
}

/// One unmet condition on one line: `lon (secondary) +0.6043 deg, tolerance 1e-5 deg`.
pub fn describe_unmet(o: &ConditionOutcome) -> String {
    format!(
        "{} ({}) {} {}, tolerance {} {}",
        o.condition,
        o.priority,
        sig(o.miss),
        unit(o.condition),
        o.tolerance,
        unit(o.condition)
    )
}

/// The unmet conditions of a judged flight, one a line: the first after `head` and the
/// verdict, the others aligned under it; a reason shared by consecutive conditions is
/// printed once, after them.
pub fn unmet_lines(head: &str, j: &Judgement) -> String {
    use std::fmt::Write as _;
    let indent = head.chars().count() + 13;
    let mut s = String::new();
    for (i, o) in j.unmet.iter().enumerate() {
        if i == 0 {
            let _ = write!(s, "{head} {:<12}", j.verdict);
        } else {
            let _ = write!(s, "{:indent$}", "");
        }
        let _ = writeln!(s, " {}", describe_unmet(o));
        let shared_with_next = j.unmet.get(i + 1).is_some_and(|n| n.reason == o.reason);
        if let Some(r) = &o.reason
            && !shared_with_next
        {
            let _ = writeln!(s, "{:indent$} reason: {r}", "");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::PerturbationConfig;

    /// Every missed condition's reason quotes the flight's miss and the best achievable one,
    /// with what the solve started after; the physics reason stays.
    #[test]
    fn missed_conditions_quote_the_best_achievable_solve() {
        let s = Scenario::default();
        let e = TerminalErrors {
            dh_m: 1556.0,
            dgamma_deg: -0.212,
            ..TerminalErrors::default()
        };
        let best = BestRecord {
            schema: BestRecord::SCHEMA,
            from_s: 20.0,
            after: "a float of alpha at t = 20.0 s".to_string(),
            errors: TerminalErrors {
                dh_m: 0.5,
                dgamma_deg: -0.202,
                ..TerminalErrors::default()
            },
            primary_miss: 2020.0,
            open_loop_miss: 2500.0,
            corrections: 7,
            tf_s: 46.0,
            start: "this flight's state".to_string(),
            candidate: "the reference from t = 20.00 s, the primary miss alone".to_string(),
            primary_met: false,
            secondary_miss: 0.0,
            convergence_tolerance: 1e-3,
            convergence_relative: 1e-6,
            converged: true,
            had_it_flown_the_reference: None,
        };
        let j = judgement(&s, &e);
        // The reason `best_reason` gives for the missed condition `c`.
        let reason = |c: Condition| {
            let o = j.unmet.iter().find(|o| o.condition == c);
            best_reason(o.expect("the condition is missed"), &s, &e, &best)
        };
        let r = reason(Condition::Gamma);
        assert!(
            r.starts_with("gamma -0.2120 deg; best achievable after a float of alpha at t = 20.0 s: -0.2020 deg (out of reach"),
            "{r}"
        );
        let r = reason(Condition::H);
        assert!(
            r.contains(
                ": +0.5000 m (reachable: the best from this flight's state at t = 20.0 s meets it; the guidance fell short"
            ),
            "{r}"
        );
        let f = best_flight_reason(&s, &e, &best);
        assert!(
            f.contains("primary miss 2020 gate tolerances") && f.contains("out of reach"),
            "{f}"
        );
    }

    /// PEG's own conditions: the target itself meets them; the same cut-off with the heading
    /// off by 1e-3 deg is in another plane (and only that is missed); a cut-off elsewhere
    /// along the target orbit (downrange free) is in the target plane.
    #[test]
    fn peg_targets_judge_radius_speed_gamma_and_the_plane() {
        let s = Scenario::default();
        let target = StateDeg {
            h_m: 144_000.0,
            lon_deg: 2.4,
            lat_deg: 2.0,
            v_mps: 6733.0,
            gamma_deg: 0.0,
            chi_deg: 0.0,
            m_kg: 10_800.0,
        };
        let p = peg_targets(&s, &target, &target);
        assert!(p.met && p.plane_deg == 0.0, "{p:?}");
        let turned = StateDeg {
            chi_deg: 1e-3,
            ..target
        };
        let p = peg_targets(&s, &turned, &target);
        assert_eq!(p.unmet, ["plane"]);
        assert!((p.plane_deg - 1e-3).abs() < 1e-6, "{p:?}");
        // On the equator heading east, the target orbit is the equator: a cut-off further
        // east on it is in the target plane.
        let equator = StateDeg {
            lat_deg: 0.0,
            ..target
        };
        let further = StateDeg {
            lon_deg: 3.0,
            ..equator
        };
        let p = peg_targets(&s, &further, &equator);
        assert!(p.met, "{p:?}");
    }

    #[test]
    fn verdict_classes() {
        let mut s = Scenario::default();
        let ok = TerminalErrors::default();
        assert_eq!(judgement(&s, &ok).verdict, Verdict::Met);
        let lon = TerminalErrors {
            dlon_deg: 0.6,
            ..ok
        };
        s.perturbation = PerturbationConfig {
            k_t: 0.85,
            ..PerturbationConfig::default()
        };
        let j = judgement(&s, &lon);
        assert_eq!(j.verdict, Verdict::PrimaryMet);
        assert_eq!(j.unmet.len(), 1);
        assert!(j.unmet[0].reason.as_deref().unwrap().contains("overflies"));
        let h = TerminalErrors { dh_m: 50.0, ..lon };
        let j = judgement(&s, &h);
        assert_eq!(j.verdict, Verdict::Missed);
        assert_eq!(
            describe_unmet(&j.unmet[0]),
            "h (primary) +50.00 m, tolerance 1 m"
        );
    }
}
