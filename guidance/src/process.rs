//! The guidance process loop: states in, commands and cycle reports out.

use std::io::Write;

use anyhow::{Context, bail};
use shared_types::cli::{Resolved, RunArgs, one_line};
use shared_types::clock::now_ns;
use shared_types::messages::{
    CycleReport, CycleStatus, GuidanceCommand, GuidanceMode, StateSample,
};
use shared_types::records::{GuidanceRecord, write_atomic};
use shared_types::service::{
    COMMAND_EVENT, IpcNode, Listener, Liveness, Notifier, Preloaned, Publisher, RunConfig,
    STATE_EVENT, Subscriber, liveness_of, make_node, open_listener, open_notifier, publish,
    publisher_for, refusal_in, run_config, subscriber_for,
};
use shared_types::stop;
use shared_types::wait::{WakeMode, wait_until};
use shared_types::worker::{Answer, Control};

use crate::driver::{GuidanceDriver, Mission, mission};
use crate::peg::PegOutcome;
use crate::predict::AxisModel;
use crate::report::reference_json;

/// Options of the guidance loop beyond the common flags.
#[derive(Debug, Clone)]
pub struct GuidanceOptions {
    /// Unguided, linear or QP.
    pub mode: GuidanceMode,
    /// Busy-poll or event wake-up while waiting for states.
    pub wake: WakeMode,
}

pub use shared_types::records::COMMANDS_HEADER;

/// The columns a `peg` flight's `commands.csv` has after [`COMMANDS_HEADER`]'s, where the
/// PMPC's solver columns (`linearize_ns`, `qp_iterations`, `qp_active_rows`,
/// `secondary_pins`: 0) do not apply: the time to go after the cycle, s; the UPFG passes the
/// cycle made (0: the last command held); and the time-to-go change of its last pass, s (the
/// passes stop below 1e-4 s; empty when no pass ran).
pub const PEG_COMMANDS_COLUMNS: &str = "tgo_s,peg_passes,peg_tgo_change_s";

/// Name of the plant's iceoryx2 node (see `plant::process`).
pub const PLANT_NODE: &str = "plant";

/// How long the guidance waits for a state before it looks at the node list (is the plant
/// still alive?), and how often it looks again while no state comes, ns. A dead plant is
/// noticed within about this plus one node-list look.
pub const PLANT_CHECK_NS: u64 = 100_000_000;

/// The command bounds the command rows are judged against, rad: the commands whose estimated
/// deflection `kc_est u` is inside the actuator's deflection bounds, within the command range
/// (`Pmpc::command_bounds`).
#[derive(Debug, Clone, Copy)]
struct Bounds {
    min: [f64; 2],
    max: [f64; 2],
}

/// The state subscriber and what the guidance learnt from it.
struct Intake {
    sub: Subscriber<StateSample>,
    run_hash: u64,
    period: u64,
    newest_seq: u64,
    newest_tick: Option<u64>,
    last_answered: Option<u64>,
    /// The plant's last state has come.
    finished_seen: bool,
    rejected: u64,
    first_state_tick: Option<u64>,
}

/// What one drain of the state queue found.
enum Drained {
    /// Nothing to answer yet.
    Nothing,
    /// The newest guidance-tick state not answered yet, and when it was received.
    Answer(StateSample, u64),
    /// The plant's last state, with no guidance-tick state left to answer.
    Finished,
}

impl Intake {
    /// Takes every queued state: the newest guidance-tick state not answered yet, or the
    /// plant's last state.
    fn drain(&mut self) -> anyhow::Result<Drained> {
        stop::check()?;
        let mut pick: Option<(StateSample, u64)> = None;
        let mut finished = false;
        while let Some(smp) = self.sub.receive().context("guidance: receiving states")? {
            let st = *smp.payload();
            let t = now_ns();
            if st.is_valid(self.run_hash).is_err() || st.seq <= self.newest_seq {
                self.rejected += 1;
                continue;
            }
            self.newest_seq = st.seq;
            self.first_state_tick.get_or_insert(st.tick);
            self.newest_tick = Some(self.newest_tick.map_or(st.tick, |n| n.max(st.tick)));
            finished |= st.last == 1;
            let fresh = self.last_answered.is_none_or(|a| st.tick > a);
            if st.last == 0 && st.tick % self.period == 0 && fresh {
                pick = Some((st, t));
            }
        }
        // A guidance-tick state that came with the final one is still answered (then the
        // loop ends): whether both arrive in one drain depends on timing, and the commands
        // must not (lockstep runs are deterministic).
        self.finished_seen |= finished;
        Ok(match (pick, finished) {
            (Some((st, t)), _) => Drained::Answer(st, t),
            (None, true) => Drained::Finished,
            (None, false) => Drained::Nothing,
        })
    }
}

/// One run of the guidance process: its ports, its law and its files.
struct GuidanceLoop<'a> {
    r: &'a Resolved,
    opt: &'a GuidanceOptions,
    intake: Intake,
    state_listener: Listener,
    /// The command's sample is loaned while the guidance waits for the state, not after its
    /// compute (see `Preloaned`).
    pub_cmd: Preloaned<GuidanceCommand>,
    pub_rep: Publisher<CycleReport>,
    cmd_event: Notifier,
    config: RunConfig,
    driver: GuidanceDriver,
    /// commands.csv, opened at the first state: a guidance that joins a flight already under
    /// way (a restarted one, first state after tick 0) appends to its predecessor's file.
    csv: Option<std::io::BufWriter<std::fs::File>>,
    totals: GuidanceRecord,
    plant_seen: bool,
}

/// The guidance's iceoryx2 ports, kept across the flights of a worker.
struct Ports {
    sub: Subscriber<StateSample>,
    state_listener: Listener,
    pub_cmd: Preloaned<GuidanceCommand>,
    pub_rep: Publisher<CycleReport>,
    cmd_event: Notifier,
}

/// Opens the guidance's ports on `node`.
fn open_ports(node: &IpcNode) -> anyhow::Result<Ports> {
    let sub = subscriber_for::<StateSample>(node)?;
    let pub_cmd = Preloaned::new(publisher_for::<GuidanceCommand>(node)?);
    pub_cmd
        .preload()
        .context("guidance: loaning a command sample")?;
    Ok(Ports {
        sub,
        pub_cmd,
        pub_rep: publisher_for::<CycleReport>(node)?,
        cmd_event: open_notifier(node, COMMAND_EVENT)?,
        state_listener: open_listener(node, STATE_EVENT)?,
    })
}

/// Guides one run until the plant's last state.
pub fn run_guidance(r: &Resolved, opt: &GuidanceOptions) -> anyhow::Result<GuidanceRecord> {
    // The reference first: a scenario whose reference cannot be computed is bad input, found
    // before any port is open (no peer waits for this guidance then).
    let m = mission(&r.scenario).map_err(|e| NoReference(e.to_string()))?;
    let node = make_node(&r.run, "guidance").context("guidance: creating the iceoryx2 node")?;
    let ports = open_ports(&node)?;
    let text = reference_text(r, &m)?;
    fly_one(r, opt, (&m, &text), ports, &mut || Ok(())).0
}

/// The text of `reference.json` for the flight `r` of reference `m`.
fn reference_text(r: &Resolved, m: &Mission) -> anyhow::Result<String> {
    let s = &r.scenario;
    serde_json::to_string_pretty(&reference_json(m, &s.vehicle, &s.initial.to_state()))
        .context("guidance: serialising the reference")
}

/// The references a worker computed, with their `reference.json` texts, by what they depend
/// on: campaign flights that share the reference's inputs (a dispersed thrust or fault, the
/// same initial state and vehicle) compute it once.
#[derive(Default)]
struct ReferenceCache {
    entries: Vec<(String, Mission, String)>,
}

impl ReferenceCache {
    /// At most this many references are kept (the oldest goes first).
    const SIZE: usize = 8;

    /// What the reference and its file depend on ([`crate::driver::mission_key`]).
    fn key(s: &shared_types::scenario::Scenario) -> String {
        crate::driver::mission_key(s)
    }

    /// The reference of flight `r` and its file's text, computed on a miss.
    fn get(&mut self, r: &Resolved) -> anyhow::Result<(Mission, String)> {
        let key = Self::key(&r.scenario);
        if let Some((_, m, text)) = self.entries.iter().find(|(k, _, _)| *k == key) {
            return Ok((m.clone(), text.clone()));
        }
        let m = mission(&r.scenario).map_err(|e| NoReference(e.to_string()))?;
        let text = reference_text(r, &m)?;
        if self.entries.len() >= Self::SIZE {
            self.entries.remove(0);
        }
        self.entries.push((key, m.clone(), text.clone()));
        Ok((m, text))
    }
}

/// Guides one flight on open ports (reference `m`, its file's text) and writes its files; `ready` is called
/// once the reference is written and the law set up. Gives the ports back for the next
/// flight of a worker (`None` when the flight could not be set up).
fn fly_one(
    r: &Resolved,
    opt: &GuidanceOptions,
    (m, reference_text): (&Mission, &str),
    ports: Ports,
    ready: &mut dyn FnMut() -> anyhow::Result<()>,
) -> (anyhow::Result<GuidanceRecord>, Option<Ports>) {
    let s = &r.scenario;
    let set_up = (|| {
        std::fs::write(r.out.join("reference.json"), reference_text)
            .context("guidance: writing reference.json")?;
        let driver = GuidanceDriver::new(s, m, opt.mode, r.clock, r.tag)
            .context("guidance: setting up the guidance law")?;
        ready()?;
        anyhow::Ok(driver)
    })();
    let driver = match set_up {
        Ok(d) => d,
        Err(e) => return (Err(e), Some(ports)),
    };
    let mut l = GuidanceLoop {
        r,
        opt,
        intake: Intake {
            sub: ports.sub,
            run_hash: r.tag,
            period: u64::from(s.guidance.period_ticks.max(1)),
            newest_seq: 0,
            newest_tick: None,
            last_answered: None,
            finished_seen: false,
            rejected: 0,
            first_state_tick: None,
        },
        state_listener: ports.state_listener,
        pub_cmd: ports.pub_cmd,
        pub_rep: ports.pub_rep,
        cmd_event: ports.cmd_event,
        config: run_config(&r.run),
        driver,
        csv: None,
        totals: GuidanceRecord::new(),
        plant_seen: false,
    };
    let result = l.fly_and_write();
    let ports = Ports {
        sub: l.intake.sub,
        state_listener: l.state_listener,
        pub_cmd: l.pub_cmd,
        pub_rep: l.pub_rep,
        cmd_event: l.cmd_event,
    };
    (result, Some(ports))
}

/// Exit status of a guidance that gave up on its plant ([`PlantGone`]), as the plant's and
/// the monitor's for a peer gone.
pub const PEER_GONE_EXIT: u8 = 3;

/// Exit status of a guidance that failed on its own (a file it cannot write, an iceoryx2
/// port it cannot use, a law it cannot set up).
pub const OWN_FAILURE_EXIT: u8 = 1;

/// The exit status of a guidance whose flight ended with `e` (`docs/failure.md`, "Exit
/// statuses"): 130 stopped by a signal; 2 bad input (no reference, a worker's bad order, a
/// second guidance of the run, an unusable run id or root); [`PEER_GONE_EXIT`] the plant
/// gone (no state within the timeout, or its node dead or gone); [`OWN_FAILURE_EXIT`]
/// otherwise.
pub fn failure_status(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<stop::Stopped>().is_some() {
        stop::STOPPED_EXIT
    } else if e.downcast_ref::<NoReference>().is_some()
        || e.downcast_ref::<BadOrder>().is_some()
        || refusal_in(e).is_some()
    {
        2
    } else if e.downcast_ref::<PlantGone>().is_some() {
        PEER_GONE_EXIT
    } else {
        OWN_FAILURE_EXIT
    }
}

/// `guidance --worker`: one node and its ports for every flight the launcher orders on stdin
/// (see [`shared_types::worker`]); ends at the end of stdin, on a signal, or when a flight
/// leaves the ports unusable. `mode` is the flags' mode (`None`: each order's, else the
/// scenario's).
pub fn serve_guidance(
    base: &RunArgs,
    mode: Option<GuidanceMode>,
    wake: WakeMode,
) -> anyhow::Result<()> {
    let r0 = base.resolve()?;
    let node = make_node(&r0.run, "guidance").context("guidance: creating the iceoryx2 node")?;
    let mut ports = Some(open_ports(&node)?);
    let mut references = ReferenceCache::default();
    // Up: the launcher starts the next process only now (ports are opened in order).
    Answer::Ready(0).send()?;
    let control = Control::start();
    loop {
        let Some(order) = control.next_flight("guidance", stop::check)? else {
            return Ok(());
        };
        let n = order.n;
        let set_up = base
            .for_flight(&order)
            .map_err(|e| anyhow::Error::from(BadOrder(one_line(&e.to_string()))));
        let flown = set_up.and_then(|r| {
            let (m, text) = references.get(&r)?;
            let opt = GuidanceOptions {
                mode: order.mode.or(mode).unwrap_or(r.scenario.guidance.mode),
                wake,
            };
            let p = ports
                .take()
                .context("guidance: the ports of the previous flight are gone")?;
            // What the previous flight left queued is dropped uncounted.
            while p
                .sub
                .receive()
                .context("guidance: receiving states")?
                .is_some()
            {}
            let (result, back) = fly_one(&r, &opt, (&m, &text), p, &mut || {
                Ok(Answer::Ready(n).send()?)
            });
            ports = back;
            result
        });
        let code = match &flown {
            Ok(_) => 0,
            Err(e) => {
                eprintln!("guidance: flight {n}: {e:#}");
                failure_status(e)
            }
        };
        Answer::Done(n, code).send()?;
        stop::check()?;
        if ports.is_none() {
            bail!("guidance: a flight left no usable ports");
        }
    }
}

impl GuidanceLoop<'_> {
    /// Flies, then writes commands.csv (flushed) and guidance.json whatever ended the flight.
    fn fly_and_write(&mut self) -> anyhow::Result<GuidanceRecord> {
        let flown = self.fly();
        let flushed = match self.csv.as_mut() {
            Some(w) => w.flush().context("guidance: writing commands.csv"),
            // The flight ended before a state of a guidance tick came: an empty table.
            None => open_commands_csv(
                &self.r.out.join("commands.csv"),
                0,
                self.driver.peg().is_some(),
            )
            .map(drop),
        };
        let mut totals = self.totals.clone();
        totals.rejected = self.intake.rejected;
        totals.first_state_tick = self.intake.first_state_tick;
        totals.complete = flown.is_ok();
        totals.stop_reason = flown.as_ref().err().map(|e| format!("{e:#}"));
        let written = serde_json::to_string_pretty(&totals)
            .context("guidance: serialising guidance.json")
            .and_then(|text| {
                write_atomic(&self.r.out.join("guidance.json"), &text)
                    .context("guidance: writing guidance.json")
            });
        flown?;
        flushed?;
        written?;
        Ok(totals)
    }

    /// Answers every guidance-tick state until the plant's last one, then sends the final
    /// cycle report (`last = 1`): the monitor learns that the guidance ended with the
    /// flight, not before it.
    fn fly(&mut self) -> anyhow::Result<()> {
        while !self.intake.finished_seen {
            match self.next_state()? {
                Some((state, received_ns)) => self.answer(&state, received_ns)?,
                None => break,
            }
        }
        let tick = self.intake.newest_tick.unwrap_or(0);
        let mut rep = self.driver.final_report(tick);
        rep.rejected_messages = self.intake.rejected;
        publish(&self.pub_rep, rep).context("guidance: publishing the final cycle report")?;
        Ok(())
    }

    /// The newest guidance-tick state not answered yet (`None`: the plant's last state came
    /// with nothing left to answer); while none comes, looks every [`PLANT_CHECK_NS`] whether
    /// the plant is still alive.
    fn next_state(&mut self) -> anyhow::Result<Option<(StateSample, u64)>> {
        let r = self.r;
        let wait_start = now_ns();
        loop {
            let waited = now_ns().saturating_sub(wait_start);
            let slice = PLANT_CHECK_NS
                .min(r.timeout_ns.saturating_sub(waited))
                .max(1);
            let seq_before = self.intake.newest_seq;
            let intake = &mut self.intake;
            let got = wait_until(self.opt.wake, Some(&self.state_listener), slice, || {
                Ok::<_, anyhow::Error>(match intake.drain()? {
                    Drained::Nothing => None,
                    Drained::Answer(st, t) => Some(Some((st, t))),
                    Drained::Finished => Some(None),
                })
            })?;
            if let Some(got) = got {
                self.plant_seen = true;
                return Ok(got);
            }
            if now_ns().saturating_sub(wait_start) >= r.timeout_ns {
                return Err(PlantGone(format!(
                    "guidance: no state from plant for {:.1} s (is the plant process alive, with run id {}?)",
                    r.timeout_ns as f64 * 1e-9,
                    r.run.as_str()
                ))
                .into());
            }
            self.plant_seen |= self.intake.newest_tick.is_some();
            if self.intake.newest_seq != seq_before {
                // States are coming (just none of a guidance tick yet): the plant is alive.
                continue;
            }
            self.check_plant()?;
        }
    }

    /// Fails naming the plant when its node is dead or gone after it was seen.
    fn check_plant(&mut self) -> anyhow::Result<()> {
        let gone = match liveness_of(&self.config, [PLANT_NODE]) {
            Some([Liveness::Alive]) => {
                self.plant_seen = true;
                None
            }
            Some([Liveness::Dead]) if self.plant_seen => Some("died (its iceoryx2 node is dead)"),
            Some([Liveness::Absent]) if self.plant_seen => Some("left (its iceoryx2 node is gone)"),
            _ => None,
        };
        match gone {
            Some(how) => Err(PlantGone(format!(
                "guidance: the plant process {how} before the end of the flight (last state seen: tick {}); stopping after {} cycles",
                self.intake
                    .newest_tick
                    .map_or_else(|| "none".to_owned(), |t| t.to_string()),
                self.totals.cycles
            ))
            .into()),
            None => Ok(()),
        }
    }

    /// One guidance cycle on `state`: the command and the cycle report out, then the row of
    /// commands.csv.
    fn answer(&mut self, state: &StateSample, received_ns: u64) -> anyhow::Result<()> {
        if self.csv.is_none() {
            self.csv = Some(open_commands_csv(
                &self.r.out.join("commands.csv"),
                state.tick,
                self.driver.peg().is_some(),
            )?);
        }
        let solve_start = now_ns();
        let (mut cmd, mut rep) = self
            .driver
            .on_state(state)
            .with_context(|| format!("guidance: cycle on the state of tick {}", state.tick))?;
        let solve_end = now_ns();
        cmd.stamp_state_received_ns = received_ns;
        cmd.stamp_solve_start_ns = solve_start;
        cmd.stamp_solve_end_ns = solve_end;
        rep.rejected_messages = self.intake.rejected;
        cmd.stamp_published_ns = now_ns();
        self.pub_cmd
            .publish(cmd)
            .context("guidance: publishing a command")?;
        self.cmd_event
            .notify()
            .context("guidance: notifying the command event")?;
        publish(&self.pub_rep, rep).context("guidance: publishing a cycle report")?;
        self.intake.last_answered = Some(state.tick);
        let t = &mut self.totals;
        t.first_answered_tick.get_or_insert(state.tick);
        t.cycles += 1;
        t.corrections += u64::from(rep.corrections);
        t.fallbacks += u64::from(rep.status == CycleStatus::Fallback.as_u8());
        note_faults(&mut t.actuator_faults, self.driver.pmpc());
        if let Some(csv) = self.csv.as_mut() {
            let (min, max) = self.driver.pmpc().command_bounds();
            command_row(
                csv,
                &cmd,
                &rep,
                state,
                Bounds { min, max },
                self.driver.pmpc().axes(),
                self.driver.peg_outcome(),
            )?;
            // One write per cycle, after the command went out: a killed guidance loses no
            // row.
            csv.flush().context("guidance: writing commands.csv")?;
        }
        self.pub_cmd
            .preload()
            .context("guidance: loaning a command sample")?;
        Ok(())
    }
}

/// Adds to `faults` the actuator faults `pmpc` detected since the last call (once each, and
/// says so on stderr: a fault is news worth a line).
fn note_faults(
    faults: &mut Vec<shared_types::records::DetectedFaultRecord>,
    pmpc: &crate::pmpc::Pmpc,
) {
    for (c, d) in pmpc.fault_detections().iter().enumerate() {
        let axis = ["alpha", "beta"][c];
        let Some(d) = d else { continue };
        if faults.iter().any(|f| f.axis == axis) {
            continue;
        }
        let r = shared_types::records::DetectedFaultRecord {
            axis: axis.to_string(),
            detected_at_s: d.t_s,
            model: d.model.name().to_string(),
            angle_deg: d.model.value_rad().to_degrees(),
        };
        eprintln!(
            "guidance: {axis} actuator fault detected at t = {:.2} s: {} at {:.3} deg; steering with the other axis and the cut-off from now on",
            r.detected_at_s, r.model, r.angle_deg
        );
        faults.push(r);
    }
}

/// The commands.csv cells of one axis's model: its name and its angle (empty for `follows`).
fn model_cells(m: AxisModel) -> (&'static str, String) {
    let v = m.value_rad();
    (
        m.name(),
        if v.is_finite() {
            v.to_degrees().to_string()
        } else {
            String::new()
        },
    )
}

/// Writes the commands.csv row of one cycle; a PEG cycle's row ends with its
/// [`PEG_COMMANDS_COLUMNS`].
fn command_row(
    csv: &mut impl Write,
    cmd: &GuidanceCommand,
    rep: &CycleReport,
    state: &StateSample,
    b: Bounds,
    axes: [AxisModel; 2],
    peg: Option<&PegOutcome>,
) -> std::io::Result<()> {
    let (am, av) = model_cells(axes[0]);
    let (bm, bv) = model_cells(axes[1]);
    let nodes = &cmd.node_u[..cmd.n_nodes as usize];
    let max_node = nodes
        .iter()
        .fold(0.0_f64, |a, u| a.max(u[0].abs()).max(u[1].abs()));
    // Commanded node values whose estimated deflection is outside the actuator bounds (alpha
    // and beta counted apart): the QP never produces one; the linear correction may.
    let beyond = nodes
        .iter()
        .flat_map(|u| [(0, u[0]), (1, u[1])])
        .filter(|&(c, v)| v < b.min[c] || v > b.max[c])
        .count();
    // Node values on a bound (to 1e-9 rad): how much of the flight the bounds shaped.
    let at = nodes
        .iter()
        .flat_map(|u| [(0, u[0]), (1, u[1])])
        .filter(|&(c, v)| (v - b.min[c]).abs() <= 1e-9 || (v - b.max[c]).abs() <= 1e-9)
        .count();
    write!(
        csv,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        cmd.seq,
        cmd.answers_tick,
        state.t_s,
        rep.status,
        rep.fallback_reason,
        rep.corrections,
        rep.tf_s,
        rep.kt_est,
        rep.predicted_miss[0],
        rep.predicted_miss[1].to_degrees(),
        rep.predicted_miss[2].to_degrees(),
        rep.predicted_miss[3],
        rep.predicted_miss[4].to_degrees(),
        rep.predicted_miss[5].to_degrees(),
        rep.predicted_miss_after[0],
        rep.predicted_miss_after[1].to_degrees(),
        rep.predicted_miss_after[3],
        rep.predict_ns,
        rep.linearize_ns,
        rep.solve_ns,
        rep.qp_iterations,
        max_node.to_degrees(),
        beyond,
        at,
        rep.qp_active_rows,
        rep.secondary_pins,
        am,
        av,
        bm,
        bv
    )?;
    if let Some(o) = peg {
        // The last pass's change, in seconds (the outcome keeps it relative to the time to
        // go that pass found, which is the cycle's).
        let change = match o.passes.checked_sub(1) {
            Some(k) => (o.tgo_changes[k] * o.tgo_s).to_string(),
            None => String::new(),
        };
        write!(csv, ",{},{},{change}", o.tgo_s, o.passes)?;
    }
    writeln!(csv)
}

/// A worker's flight order names a scenario or run folder that cannot be used (bad input:
/// the flight's status is 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadOrder(pub String);

/// The plant is gone: no state came within the timeout, or its node is dead or gone after it
/// was seen (the flight is lost for want of a plant: [`PEER_GONE_EXIT`]).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PlantGone(pub String);

/// The scenario's reference cannot be computed (bad input: the binary exits 2).
#[derive(Debug, thiserror::Error)]
#[error(
    "no reference for this scenario: {0}; it is set by vehicle.thrust_n, vehicle.isp_s, vehicle.burnout_mass_kg, initial.*, target.reference_conditions and target.reference_state.* (or target.target.*): is the target reachable by this vehicle?"
)]
pub struct NoReference(pub String);

/// Opens `commands.csv`: created with its header when the flight starts with this guidance
/// (`first_tick == 0`); appended to when it joins a flight under way (a restarted guidance),
/// the header written only if the file is new; a `peg` flight's header ends with
/// [`PEG_COMMANDS_COLUMNS`].
fn open_commands_csv(
    path: &std::path::Path,
    first_tick: u64,
    peg: bool,
) -> anyhow::Result<std::io::BufWriter<std::fs::File>> {
    let rejoin = first_tick > 0;
    let fresh = !rejoin
        || std::fs::metadata(path)
            .map(|m| m.len() == 0)
            .unwrap_or(true);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(rejoin)
        .truncate(!rejoin)
        .open(path)
        .context("guidance: creating commands.csv")?;
    let mut w = std::io::BufWriter::new(file);
    if fresh {
        let tail = if peg {
            format!(",{PEG_COMMANDS_COLUMNS}")
        } else {
            String::new()
        };
        writeln!(w, "{COMMANDS_HEADER}{tail}").context("guidance: writing commands.csv")?;
    }
    if rejoin {
        eprintln!("guidance: joining a flight under way at tick {first_tick}");
    }
    Ok(w)
}
