//! `cosim table`'s fault section (not in the paper): the actuator faults the
//! guidance is not told about (lock in place, float, hard-over to either bound) on each
//! axis at three times across the ~46 s burn, each flown unguided, linear, qp and with the
//! PEG baseline as real three-process lockstep flights. Every guided flight is judged by the fault criterion: its
//! primary miss (the 2-norm of the primary misses in gate tolerances) no
//! larger than the same fault flown unguided and within 10 % of the best achievable from
//! the fault time (`best.json`), every condition met that the unguided flight or the
//! best-achievable solve meets, no command beyond the actuator's bounds.
//!
//! The same faults are flown again with perturbations ([`perturb`]: kT 0.97 and 1.03, the
//! other axis at kc 0.90 from the fault time, a dispersed initial state), judged against the
//! best achievable alone where kT or kc is away from 1. Every guided flight's detection
//! delay and fallbacks are columns of `faults.csv`, summed up per fault kind
//! ([`detection`]).

mod detection;
pub mod perturb;

use std::fmt::Write as _;

use serde_json::{Value, json};
use shared_types::records::{DetectedFaultRecord, GuidanceRecord};
use shared_types::verdict::{judge, primary_miss};

use super::table::BROUGHT;
use crate::batch::{
    FlightData, FlightRun, FlightSpec, Judgement, PegTargets, error_cells, peg_targets_line,
    unmet_lines, unmet_names,
};
use crate::batch::{ReadError, SpecError};
use crate::batch::{next_judged, peg_met_count};
pub use perturb::Perturbation;
use shared_types::state::Condition;

/// The fault kinds: the name printed and the `--fault-alpha`/`--fault-beta` value.
const KINDS: [(&str, &str); 4] = [
    ("lock", "lock"),
    ("float", "float"),
    ("hard-over+", "hard-over-max"),
    ("hard-over-", "hard-over-min"),
];

/// The axes a fault is put on.
const AXES: [&str; 2] = ["alpha", "beta"];

/// Fault times across the burn, s.
const TIMES_S: [f64; 3] = [10.0, 25.0, 40.0];

/// Fault times of the faults flown with a perturbation, s: where the guidance has had time
/// to correct the perturbation before the fault, and the rest of the burn to steer around
/// it.
const PERTURBED_TIMES_S: [f64; 2] = [10.0, 25.0];

/// How far above the best achievable a guided primary miss may end (the fault criterion: 10 %).
const BEST_MARGIN: f64 = 1.10;

/// One fault of the section.
#[derive(Debug, Clone)]
pub struct FaultCase {
    /// `fault-<kind>-<axis>-<t>s`, followed by the perturbation's part
    /// ([`Perturbation::id_suffix`]).
    pub id: String,
    /// The kind as printed (`hard-over+`).
    pub kind: &'static str,
    /// The kind as the flag spells it (`hard-over-max`).
    pub flag: &'static str,
    /// `alpha` or `beta`.
    pub axis: &'static str,
    /// Fault time, s.
    pub t_s: f64,
    /// What the fault is flown with.
    pub perturbation: Perturbation,
}

impl FaultCase {
    /// The axis's index (0 alpha, 1 beta).
    fn axis_index(&self) -> usize {
        usize::from(self.axis == "beta")
    }
}

/// Every fault of the section: kind x axis x time on the nominal vehicle, then, with
/// `perturbed`, kind x axis x [`PERTURBED_TIMES_S`] with each perturbation (kT 0.97, kT
/// 1.03, the other axis at kc 0.90, a dispersed initial state: one draw per fault).
pub fn fault_cases(perturbed: bool) -> Vec<FaultCase> {
    let mut out = Vec::new();
    push_cases(&mut out, &TIMES_S, |_| Perturbation::None);
    if perturbed {
        for k in perturb::THRUST_SCALES {
            push_cases(&mut out, &PERTURBED_TIMES_S, |_| Perturbation::Thrust(k));
        }
        push_cases(&mut out, &PERTURBED_TIMES_S, |_| {
            Perturbation::OtherAxisKc(perturb::OTHER_AXIS_KC)
        });
        push_cases(&mut out, &PERTURBED_TIMES_S, Perturbation::Dispersed);
    }
    out
}

/// Appends kind x axis x `times`, the `i`-th of them flown with `perturbation(i)`.
fn push_cases(out: &mut Vec<FaultCase>, times: &[f64], perturbation: impl Fn(u64) -> Perturbation) {
    let mut i = 0;
    for (kind, flag) in KINDS {
        for axis in AXES {
            for &t_s in times {
                let perturbation = perturbation(i);
                out.push(FaultCase {
                    id: format!("fault-{flag}-{axis}-{t_s:.0}s{}", perturbation.id_suffix()),
                    kind,
                    flag,
                    axis,
                    t_s,
                    perturbation,
                });
                i += 1;
            }
        }
    }
}

/// The flights of the section, every fault in every mode, made by `flight(id, label, flags)`
/// from their `cosim run` flags.
pub fn fault_specs(
    cases: &[FaultCase],
    modes: &[&str],
    flight: impl Fn(String, String, &[&str]) -> Result<FlightSpec, SpecError>,
    brought: Option<&str>,
) -> Result<Vec<FlightSpec>, SpecError> {
    let mut specs = Vec::new();
    for c in cases {
        for &m in modes {
            let axis_flag = format!("--fault-{}", c.axis);
            let t = c.t_s.to_string();
            let k_t = c.perturbation.k_t().to_string();
            let [mode_flag, mode_value] = super::table::mode_flags(m, brought);
            let mut spec = flight(
                format!("{}-{m}", c.id),
                format!("{}/{m}", c.id),
                // The nominal vehicle (the built-in scenario flies kT 0.90) unless perturbed.
                &[
                    mode_flag,
                    mode_value,
                    "--kT",
                    &k_t,
                    &axis_flag,
                    c.flag,
                    "--fault-start-s",
                    &t,
                ],
            )?;
            // What no `cosim run` flag sets (the other axis's fault beside this one, the
            // initial state) goes into the flight's scenario, which its run folder records.
            c.perturbation.apply(&mut spec.scenario, c.axis_index());
            specs.push(spec);
        }
    }
    Ok(specs)
}

/// A fault flown in one mode, with what was read back.
pub struct FaultFlown<'a> {
    case: &'a FaultCase,
    mode: &'static str,
    run: Option<FlightRun>,
    data: Result<FlightData, ReadError>,
    judgement: Option<Judgement>,
    /// PEG flights: the conditions PEG aims at.
    peg: Option<PegTargets>,
    /// The primary miss in gate tolerances.
    primary: Option<f64>,
    /// What the guidance detected (`guidance.json`; empty unguided).
    detected: Vec<DetectedFaultRecord>,
    /// Cycles that fell back (`guidance.json`; `None` without one).
    fallbacks: Option<u64>,
    /// What a guided flight fell short of (the fault criterion); set by [`read_faults`].
    short: Vec<String>,
}

impl FaultFlown<'_> {
    /// `<case id>-<mode>`.
    pub fn id(&self) -> String {
        format!("{}-{}", self.case.id, self.mode)
    }

    /// Why the flight has no records, when it has none.
    pub fn error(&self) -> Option<&ReadError> {
        self.data.as_ref().err()
    }

    fn best_miss(&self) -> Option<f64> {
        self.data
            .as_ref()
            .ok()?
            .best
            .as_ref()
            .map(|b| b.primary_miss)
    }

    /// The best-achievable solve from the state the reference flown open loop reaches at
    /// the fault (`best.json` `had_it_flown_the_reference`, beside the solve from the
    /// flight's own state, [`FaultFlown::best_miss`]).
    fn best_reference_miss(&self) -> Option<f64> {
        self.data
            .as_ref()
            .ok()?
            .best
            .as_ref()?
            .had_it_flown_the_reference
            .as_ref()
            .map(|r| r.primary_miss)
    }

    /// The detection delay on the faulty axis, s.
    fn delay_s(&self) -> Option<f64> {
        detection::delay_s(self.case, &self.detected)
    }

    fn detected_text(&self) -> String {
        let d: Vec<String> = self
            .detected
            .iter()
            .map(|d| format!("{} {} at {:.1} s", d.axis, d.model, d.detected_at_s))
            .collect();
        if d.is_empty() {
            "none".to_string()
        } else {
            d.join(", ")
        }
    }
}

/// Reads back and judges every fault flight, in the order [`fault_specs`] flew them.
pub fn read_faults<'a>(
    cases: &'a [FaultCase],
    modes: &[&'static str],
    runs: &mut impl Iterator<Item = Option<FlightRun>>,
) -> Vec<FaultFlown<'a>> {
    let mut flown = Vec::new();
    for c in cases {
        let first = flown.len();
        for &mode in modes {
            let (run, judged) = next_judged(runs, mode);
            let primary = judged
                .data
                .as_ref()
                .ok()
                .and_then(|d| d.errors.as_ref().map(|e| primary_miss(&d.scenario, e)));
            let guidance = run
                .as_ref()
                .and_then(|r| GuidanceRecord::read(&r.dir.join("guidance.json")).ok());
            let fallbacks = guidance.as_ref().map(|g| g.fallbacks);
            let detected = guidance.map(|g| g.actuator_faults).unwrap_or_default();
            flown.push(FaultFlown {
                case: c,
                mode,
                run,
                data: judged.data,
                judgement: judged.judgement,
                peg: judged.peg,
                primary,
                detected,
                fallbacks,
                short: Vec::new(),
            });
        }
        let unguided = flown[first..]
            .iter()
            .position(|f| f.mode == "unguided")
            .map(|i| first + i);
        if let Some(u) = unguided {
            for i in first..flown.len() {
                if flown[i].mode != "unguided" {
                    let short = shortfalls(&flown[i], &flown[u]);
                    flown[i].short = short;
                }
            }
        }
    }
    flown
}

/// What a guided fault flight fell short of, against its unguided flight (at kT = kc = 1
/// only, [`Perturbation::judged_against_unguided`]) and its best-achievable solve (the
/// fault criterion), as text; empty when it holds.
fn shortfalls(guided: &FaultFlown, unguided: &FaultFlown) -> Vec<String> {
    let against_unguided = guided.case.perturbation.judged_against_unguided();
    let Ok(d) = &guided.data else {
        return vec!["the flight failed".to_string()];
    };
    let (Some(g), Some(e)) = (guided.primary, d.errors.as_ref()) else {
        return vec!["no terminal errors".to_string()];
    };
    let mut out = Vec::new();
    if let Some(u) = unguided.primary.filter(|&u| against_unguided && g > u) {
        out.push(format!("primary miss {g:.4e} above unguided {u:.4e}"));
    }
    match &d.best {
        Some(b) if g > BEST_MARGIN * b.primary_miss => out.push(format!(
            "primary miss {g:.4e} more than 10 % above the best achievable {:.4e}",
            b.primary_miss
        )),
        Some(_) => {}
        None => out.push("no best-achievable solve (best.json)".to_string()),
    }
    let met_in = |errors: Option<&shared_types::state::TerminalErrors>, c: Condition| {
        errors.is_some_and(|e| {
            judge(&d.scenario, e)
                .iter()
                .any(|o| o.condition == c && o.met)
        })
    };
    let unguided_errors = unguided.data.as_ref().ok().and_then(|u| u.errors.as_ref());
    let best_errors = d.best.as_ref().map(|b| &b.errors);
    for o in judge(&d.scenario, e).iter().filter(|o| !o.met) {
        let by = if met_in(best_errors, o.condition) {
            Some("the best-achievable solve")
        } else if against_unguided && met_in(unguided_errors, o.condition) {
            Some("the unguided flight")
        } else {
            None
        };
        if let Some(by) = by {
            out.push(format!("{} met by {by}, missed guided", o.condition));
        }
    }
    let a = &d.scenario.actuator;
    let bound = a
        .alpha_max_deg
        .max(-a.alpha_min_deg)
        .max(a.beta_max_deg)
        .max(-a.beta_min_deg);
    if d.commands.max_node_deg > bound + 1e-9 {
        out.push(format!(
            "a command of {:.1} deg beyond the {bound} deg bound",
            d.commands.max_node_deg
        ));
    }
    out
}

/// The printed fault section: one line per fault (the unguided, linear, qp, peg and best
/// primary misses), then every guided flight's verdict, shortfalls and unmet conditions; the
/// faults flown with a perturbation likewise, with a verdict line per guided flight (their
/// unmet conditions are in `table.json`); then the detection per fault kind.
pub fn print_faults(flown: &[FaultFlown]) -> String {
    let mut s = String::new();
    let nominal = flown
        .iter()
        .take_while(|f| f.case.perturbation == Perturbation::None)
        .count();
    let (alone, perturbed) = flown.split_at(nominal);
    let _ = writeln!(
        s,
        "Actuator faults the guidance is not told about (not in the paper; primary miss = 2-norm of the primary misses in gate tolerances; best = the best-achievable solve from the fault time, best.json)"
    );
    fault_rows(&mut s, alone, false);
    fault_verdicts(
        &mut s,
        alone,
        "Guided fault flights (fault criterion: primary miss <= unguided and <= 1.1 x best; every condition met that unguided or best meets; no command beyond a bound):",
        true,
    );
    if !perturbed.is_empty() {
        let _ = writeln!(
            s,
            "Actuator faults with perturbations (kT {} over the burn; kc {:.2} other = the other axis at kc {:.2} from the fault time; initial #i = draw i of the dispersed initial state, seed {})",
            perturb::THRUST_SCALES
                .map(|k| format!("{k:.2}"))
                .join(" and "),
            perturb::OTHER_AXIS_KC,
            perturb::OTHER_AXIS_KC,
            perturb::DISPERSION_SEED
        );
        fault_rows(&mut s, perturbed, true);
        fault_verdicts(
            &mut s,
            perturbed,
            "Guided flights of the perturbed faults (fault criterion: primary miss <= 1.1 x best, and with kT = kc = 1 (a dispersed initial state) also <= unguided; every condition met that best (or there unguided) meets; no command beyond a bound; unmet conditions in table.json):",
            false,
        );
    }
    s.push_str(&detection::summary(flown));
    s
}

/// One line per fault of `flown` (grouped by case): the unguided, linear, qp, peg and best
/// primary misses and what the linear flight detected; with `perturbed`, the perturbation
/// after the fault time.
fn fault_rows(s: &mut String, flown: &[FaultFlown], perturbed: bool) {
    let column = |text: String| {
        if perturbed {
            format!(" {text:<14}")
        } else {
            String::new()
        }
    };
    let _ = writeln!(
        s,
        "  {:<11} {:<5} {:>6}{} {:>11} {:>11} {:>11} {:>11} {:>11}  detected (linear)",
        "fault",
        "axis",
        "t s",
        column("perturbation".to_string()),
        "unguided",
        "linear",
        "qp",
        "peg",
        "best"
    );
    let miss = |f: Option<&FaultFlown>| {
        f.and_then(|f| f.primary)
            .map_or("—".to_string(), |m| format!("{m:.4e}"))
    };
    for group in flown.chunk_by(|a, b| a.case.id == b.case.id) {
        let mode = |m: &str| group.iter().find(|f| f.mode == m);
        let best = group
            .iter()
            .find_map(FaultFlown::best_miss)
            .map_or("—".to_string(), |m| format!("{m:.4e}"));
        let c = group[0].case;
        let _ = writeln!(
            s,
            "  {:<11} {:<5} {:>6.1}{} {:>11} {:>11} {:>11} {:>11} {:>11}  {}",
            c.kind,
            c.axis,
            c.t_s,
            column(c.perturbation.text()),
            miss(mode("unguided")),
            miss(mode("linear")),
            miss(mode("qp")),
            miss(mode("peg")),
            best,
            mode("linear").map_or("—".to_string(), FaultFlown::detected_text)
        );
    }
}

/// The verdict lines of the guided fault flights (under `title`; with `unmet`, each
/// flight's unmet conditions too) and their count.
fn fault_verdicts(s: &mut String, flown: &[FaultFlown], title: &str, unmet: bool) {
    let _ = writeln!(s, "  {title}");
    let guided: Vec<&FaultFlown> = flown.iter().filter(|f| f.mode != "unguided").collect();
    for f in &guided {
        let c = f.case;
        let perturbation = match c.perturbation {
            Perturbation::None => String::new(),
            p => format!(" {:<14}", p.text()),
        };
        let head = format!(
            "    {:<11} {:<5} {:>4.1} s{perturbation} {:<6}",
            c.kind, c.axis, c.t_s, f.mode
        );
        if f.short.is_empty() {
            let _ = writeln!(s, "{head} within the fault criterion");
        } else {
            let _ = writeln!(s, "{head} SHORT: {}", f.short.join("; "));
        }
        if let Some(j) = f
            .judgement
            .as_ref()
            .filter(|j| unmet && !j.unmet.is_empty())
        {
            s.push_str(&unmet_lines(&format!("{head}  "), j));
        }
        if let Some(p) = &f.peg {
            let indent = head.chars().count() + 2;
            let _ = writeln!(s, "{:indent$} {}", "", peg_targets_line(p));
        }
    }
    let pmpc: Vec<&&FaultFlown> = guided
        .iter()
        .filter(|f| f.mode != "peg" && f.mode != BROUGHT)
        .collect();
    let short = pmpc.iter().filter(|f| !f.short.is_empty()).count();
    let _ = writeln!(
        s,
        "  Guided fault flights: {} of {} within the fault criterion, {short} short",
        pmpc.len() - short,
        pmpc.len()
    );
    let peg: Vec<&&FaultFlown> = guided.iter().filter(|f| f.mode == "peg").collect();
    if !peg.is_empty() {
        let short = peg.iter().filter(|f| !f.short.is_empty()).count();
        let _ = writeln!(
            s,
            "  PEG fault flights (not counted above; PEG has no fault detection): {} of {} within the fault criterion, {short} short; {}",
            peg.len() - short,
            peg.len(),
            peg_met_count(peg.iter().map(|f| f.peg.as_ref()))
        );
    }
}

/// The section in `table.json`: one entry per fault flight.
pub fn faults_json(flown: &[FaultFlown]) -> Value {
    Value::Array(flown.iter().map(fault_entry).collect())
}

/// One fault flight's entry in `table.json`.
fn fault_entry(f: &FaultFlown) -> Value {
    let d = f.data.as_ref().ok();
    let mut entry = json!({
        "id": f.id(),
        "fault": f.case.flag,
        "axis": f.case.axis,
        "fault_start_s": f.case.t_s,
        "perturbation": f.case.perturbation.text(),
        "kT": f.case.perturbation.k_t(),
        "kc_other_axis": f.case.perturbation.other_axis_kc(),
        "dispersion_draw": f.case.perturbation.dispersion_draw(),
        "initial": d.map(|d| d.scenario.initial),
        "mode": f.mode,
        "dir": f.run.as_ref().map(|r| r.dir.display().to_string()),
        "flight_error": f.data.as_ref().err().map(ToString::to_string),
        "errors": d.and_then(|d| d.errors.as_ref()).map_or(Value::Null, |e| json!(e)),
        "primary_miss": f.primary,
        "best_primary_miss": f.best_miss(),
        "best_reference_primary_miss": f.best_reference_miss(),
        "best": d.and_then(|d| d.best.as_ref()),
        "detected": f.detected,
        "detection_delay_s": f.delay_s(),
        "corrections": d.map(|d| d.counts.corrections),
        "fallbacks": d.map(|d| d.counts.fallbacks),
        "max_node_deg": d.map(|d| d.commands.max_node_deg),
        "verdict": f.judgement.as_ref().map(|j| j.verdict),
        "unmet": f.judgement.as_ref().map_or(json!([]), |j| json!(j.unmet)),
        "short_of_fault_criterion": f.short,
    });
    if f.mode == "peg" {
        entry["peg_targets"] = json!(f.peg);
    }
    entry
}

/// `faults.csv`: one row per fault flight.
pub fn faults_csv(flown: &[FaultFlown]) -> String {
    let mut s = String::from(
        "case,fault,axis,fault_start_s,kT,kc_other_axis,dispersion_draw,mode,dh_m,dlon_deg,dlat_deg,dV_mps,dgamma_deg,dchi_deg,dm_kg,primary_miss,best_primary_miss,best_reference_primary_miss,verdict,unmet,detected,detection_delay_s,fallbacks,short\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for f in flown {
        let e = f.data.as_ref().ok().and_then(|d| d.errors);
        let p = f.case.perturbation;
        let case = [
            f.case.id.clone(),
            f.case.flag.to_string(),
            f.case.axis.to_string(),
            f.case.t_s.to_string(),
            p.k_t().to_string(),
            opt(p.other_axis_kc()),
            p.dispersion_draw().map_or(String::new(), |i| i.to_string()),
            f.mode.to_string(),
        ];
        let verdict = f
            .judgement
            .as_ref()
            .map_or(String::new(), |j| j.verdict.to_string());
        // Detections on both axes are joined by a comma: quoted then.
        let detected = match f.detected.len() {
            0 => String::new(),
            1 => f.detected_text(),
            _ => format!("\"{}\"", f.detected_text()),
        };
        // Shortfalls hold commas and semicolons: quoted.
        let short = format!("\"{}\"", f.short.join(" | ").replace('"', "'"));
        let cols: Vec<String> = case
            .into_iter()
            .chain(error_cells(e))
            .chain([
                opt(f.primary),
                opt(f.best_miss()),
                opt(f.best_reference_miss()),
                verdict,
                unmet_names(f.judgement.as_ref()),
                detected,
                opt(f.delay_s()),
                f.fallbacks.map_or(String::new(), |n| n.to_string()),
                short,
            ])
            .collect();
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::ClockMode;

    #[test]
    fn the_section_flies_every_kind_on_both_axes_at_three_times_in_every_mode() {
        let cases = fault_cases(false);
        assert_eq!(cases.len(), 4 * 2 * 3);
        let ids: std::collections::BTreeSet<_> = cases.iter().map(|c| c.id.clone()).collect();
        assert_eq!(ids.len(), cases.len(), "ids are unique");
        let flight = |id: String, label: String, flags: &[&str]| {
            FlightSpec::from_run_flags(&id, ClockMode::Lockstep, flags, id.clone().into())
                .map(|s| s.labelled(label))
        };
        let specs = fault_specs(&cases, &["unguided", "linear", "qp"], flight, None).unwrap();
        assert_eq!(specs.len(), 72);
        assert!(specs.iter().all(|s| s.guidance_exec.is_none()));
        let brought =
            fault_specs(&cases[..1], &["linear", BROUGHT], flight, Some("/bin/true")).unwrap();
        assert_eq!(brought[1].id, format!("{}-brought", cases[0].id));
        let g = brought[1].guidance_exec.as_ref().map(|g| g.command_line());
        assert_eq!(g.as_deref(), Some("/bin/true"));
        assert_eq!(
            brought[1].scenario.perturbation,
            brought[0].scenario.perturbation
        );
        let s = &specs[3 * 3 + 1];
        assert_eq!(s.id, "fault-lock-beta-10s-linear");
        assert_eq!(s.label, "fault-lock-beta-10s/linear");
        assert_eq!(s.mode.name(), "linear");
        // The nominal vehicle with the fault alone.
        let p = &s.scenario.perturbation;
        assert_eq!(p.k_t, 1.0);
        assert_eq!(
            p.beta_fault,
            shared_types::scenario::ActuatorFault::LockInPlace
        );
        assert_eq!(p.alpha_fault, shared_types::scenario::ActuatorFault::None);
        assert_eq!(p.fault_start_s, 10.0);
    }

    #[test]
    fn the_perturbed_faults_follow_the_faults_alone_with_their_perturbation_in_the_scenario() {
        use shared_types::scenario::ActuatorFault;
        let alone = fault_cases(false);
        let cases = fault_cases(true);
        assert_eq!(cases.len(), 24 + 4 * 4 * 2 * 2);
        // The faults alone come first, as they were.
        let ids = |c: &[FaultCase]| c.iter().map(|c| c.id.clone()).collect::<Vec<_>>();
        assert_eq!(ids(&cases[..24]), ids(&alone));
        let unique: std::collections::BTreeSet<_> = ids(&cases).into_iter().collect();
        assert_eq!(unique.len(), cases.len(), "ids are unique");
        let flight = |id: String, _label: String, flags: &[&str]| {
            FlightSpec::from_run_flags(&id, ClockMode::Lockstep, flags, id.clone().into())
        };
        let find = |id: &str| {
            let c = cases.iter().find(|c| c.id == id).expect(id);
            let specs = fault_specs(std::slice::from_ref(c), &["qp"], flight, None).unwrap();
            (c.clone(), specs[0].scenario.clone())
        };
        let (c, s) = find("fault-lock-alpha-10s-kT-0.97");
        assert_eq!(c.perturbation, Perturbation::Thrust(0.97));
        assert_eq!(s.perturbation.k_t, 0.97);
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::None);
        assert_eq!(
            s.initial,
            shared_types::scenario::Scenario::default().initial
        );
        let (_, s) = find("fault-float-beta-25s-kc-0.90");
        assert_eq!(s.perturbation.k_t, 1.0);
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::Float);
        assert_eq!(s.perturbation.alpha_fault, ActuatorFault::Loe { kc: 0.9 });
        assert_eq!(s.perturbation.fault_start_s, 25.0);
        // One dispersion draw per fault, in order.
        let draws: Vec<u64> = cases
            .iter()
            .filter_map(|c| c.perturbation.dispersion_draw())
            .collect();
        assert_eq!(draws, (0..16).collect::<Vec<_>>());
        let (c, s) = find("fault-hard-over-min-beta-25s-dispersed-15");
        assert_eq!(c.perturbation, Perturbation::Dispersed(15));
        assert_eq!(s.initial, perturb::dispersed_initial(15));
        assert_eq!(s.perturbation.k_t, 1.0);
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::HardOverMin);
    }
}
