//! The smallest guidance process: flies the run's reference profile open loop, on the wire
//! protocol of docs/interface.md. Copy this crate and replace [`law`] with your own.
//!
//! `cosim run --guidance-exec target/release/rust-guidance` starts it with the run in
//! `PMPC_*` environment variables; in lockstep its `trajectory.csv` is byte-identical to
//! `cosim run --mode unguided`'s.

use std::time::Duration;

use anyhow::{Context, bail};
use shared_types::clock::now_ns;
use shared_types::messages::{
    CycleReport, CycleStatus, GuidanceCommand, GuidanceMode, MAX_NODES, StateSample,
};
use shared_types::records::ReferenceRecord;
use shared_types::service::{
    COMMAND_EVENT, Liveness, STATE_EVENT, liveness_of, make_node, open_listener, open_notifier,
    publish, publisher_for, run_config, subscriber_for, validate_run_id, wait_event,
};
use shared_types::state::NX;

/// A control profile: node times (s) and controls `[alpha, beta]` (rad) on `[t0_s, tf_s]`.
struct Profile {
    t0_s: f64,
    tf_s: f64,
    t_s: Vec<f64>,
    u: Vec<[f64; 2]>,
}

/// The guidance law: the profile to fly from `state` on. This one is open loop.
fn law(reference: &Profile, _state: &StateSample) -> Profile {
    Profile {
        t0_s: reference.t0_s,
        tf_s: reference.tf_s,
        t_s: reference.t_s.clone(),
        u: reference.u.clone(),
    }
}

/// A `PMPC_*` variable cosim run --guidance-exec sets.
fn var(name: &str) -> anyhow::Result<String> {
    std::env::var(name)
        .with_context(|| format!("{name} is not set (cosim run --guidance-exec sets it)"))
}

/// The run's reference profile and target, from `reference.json`.
fn reference(path: &str) -> anyhow::Result<(Profile, [f64; NX])> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
    let r: ReferenceRecord =
        serde_json::from_str(&text).with_context(|| format!("parsing {path}"))?;
    let target: [f64; NX] = r.target.to_state().into();
    let profile = Profile {
        t0_s: 0.0,
        tf_s: r.tf_s,
        t_s: r.nodes.iter().map(|n| n.t_s).collect(),
        u: r.nodes.iter().map(|n| [n.alpha_rad, n.beta_rad]).collect(),
    };
    Ok((profile, target))
}

fn main() -> anyhow::Result<()> {
    let run = validate_run_id(&var("PMPC_RUN_ID")?)?;
    let period: u64 = var("PMPC_PERIOD_TICKS")?
        .parse()
        .context("PMPC_PERIOD_TICKS")?;
    let timeout_s: f64 = var("PMPC_TIMEOUT_S")?.parse().context("PMPC_TIMEOUT_S")?;
    let (reference, target) = reference(&var("PMPC_REFERENCE")?)?;
    if reference.t_s.len() > MAX_NODES {
        bail!("the reference has more than {MAX_NODES} nodes");
    }
    // PMPC_ICEORYX2_ROOT is read by make_node and run_config themselves.
    let node = make_node(&run, "guidance")?;
    let states = subscriber_for::<StateSample>(&node)?;
    let commands = publisher_for::<GuidanceCommand>(&node)?;
    let reports = publisher_for::<CycleReport>(&node)?;
    let wake_plant = open_notifier(&node, COMMAND_EVENT)?;
    let state_event = open_listener(&node, STATE_EVENT)?;
    let config = run_config(&run);
    let (mut seq, mut newest_seq, mut answered, mut waited_since) = (0u64, 0u64, None, now_ns());
    loop {
        wait_event(&state_event, Some(Duration::from_millis(100)))?;
        // Every queued state: the newest guidance-tick one not answered yet is the one to
        // answer (lockstep sends one at a time; real time may have queued several).
        let (mut pick, mut last) = (None, false);
        while let Some(sample) = states.receive()? {
            let st = *sample.payload();
            if st.is_valid(run.hash()).is_err() || st.seq <= newest_seq {
                continue;
            }
            newest_seq = st.seq;
            last |= st.is_last();
            if !st.is_last() && st.tick % period == 0 && answered.is_none_or(|a| st.tick > a) {
                pick = Some((st, now_ns()));
            }
        }
        if let Some((st, received)) = pick {
            let start = now_ns();
            let p = law(&reference, &st);
            seq += 1;
            let mut cmd = GuidanceCommand {
                run_id: run.hash(),
                seq,
                answers_tick: st.tick,
                mode: GuidanceMode::Unguided.as_u8(),
                status: CycleStatus::GateSkip.as_u8(),
                stamp_state_published_ns: st.stamp_published_ns,
                stamp_state_received_ns: received,
                stamp_solve_start_ns: start,
                ..GuidanceCommand::zeroed()
            };
            cmd.set_profile(p.t0_s, p.tf_s, &p.t_s, &p.u)?;
            cmd.stamp_solve_end_ns = now_ns();
            cmd.stamp_published_ns = now_ns();
            publish(&commands, cmd)?;
            wake_plant.notify()?;
            // Optional: the cycle report gives the monitor the target (terminal errors)
            // and the compute time.
            let mut rep = CycleReport {
                run_id: run.hash(),
                seq,
                answers_tick: st.tick,
                kt_est: 1.0,
                tf_s: p.tf_s,
                compute_ns: cmd.stamp_solve_end_ns - received,
                status: CycleStatus::GateSkip.as_u8(),
                ..CycleReport::zeroed()
            };
            rep.target = target;
            publish(&reports, rep)?;
            answered = Some(st.tick);
            waited_since = now_ns();
        }
        if last {
            return Ok(());
        }
        if pick.is_none() && now_ns() - waited_since > 100_000_000 {
            if let Some([Liveness::Dead | Liveness::Absent]) = liveness_of(&config, ["plant"]) {
                bail!("the plant process is gone before the end of the flight");
            }
            if now_ns() - waited_since > (timeout_s * 1e9) as u64 {
                bail!("no state from plant for {timeout_s} s");
            }
        }
    }
}
