//! Real flights: `cosim run` in real time (and, for SCHED_FIFO, the three processes started
//! by hand, since `cosim run` has no real-time flags), their summary.json and ticks.csv; the
//! lockstep batch timing.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use shared_types::service::{cleanup_run, validate_run_id};
use shared_types::wait::WakeMode;

use crate::stats::Pct;

/// One real-time flight to fly.
#[derive(Debug, Clone)]
pub struct FlightSpec {
    /// Short name; also the run folder under the work folder.
    pub name: &'static str,
    pub wake: WakeMode,
    /// `linear` or `qp`.
    pub mode: &'static str,
    /// `(SCHED_FIFO priority, spin us)` of the plant: started by hand.
    pub fifo: Option<(u32, u32)>,
}

impl FlightSpec {
    pub fn cosim(name: &'static str, wake: WakeMode, mode: &'static str) -> FlightSpec {
        FlightSpec {
            name,
            wake,
            mode,
            fifo: None,
        }
    }

    pub fn fifo(name: &'static str, priority: u32, spin_us: u32) -> FlightSpec {
        FlightSpec {
            name,
            wake: WakeMode::Event,
            mode: "linear",
            fifo: Some((priority, spin_us)),
        }
    }

    fn wake_name(&self) -> &'static str {
        match self.wake {
            WakeMode::Busy => "busy",
            WakeMode::Event => "event",
        }
    }

    /// The command line, for the tables.
    pub fn describe(&self) -> String {
        match self.fifo {
            None => format!(
                "cosim run --clock realtime --wake {} --mode {} --quiet",
                self.wake_name(),
                self.mode
            ),
            Some((p, s)) => format!(
                "monitor & guidance --mode {} --wake {} & plant --wake {} --fifo-priority {p} --spin-us {s} (--clock realtime, kT-0.90)",
                self.mode,
                self.wake_name(),
                self.wake_name()
            ),
        }
    }
}

/// A flown flight's results.
#[derive(Debug, Clone)]
pub struct Flight {
    pub spec: FlightSpec,
    summary: serde_json::Value,
    /// Plant wake-up lateness from ticks.csv, `max(0, v)`.
    pub lateness: Pct,
    /// Ticks with a negative lateness (woke before the deadline: should never happen).
    pub early_ticks: u64,
    /// Real-time options the plant reported refused (plant.json).
    pub refused: Vec<String>,
}

impl Flight {
    /// `latency_ns.<key>` of summary.json.
    pub fn latency(&self, key: &str) -> Option<Pct> {
        Pct::of_json(self.summary.get("latency_ns")?.get(key)?)
    }

    /// `counts.<key>` of summary.json (0 when absent).
    pub fn count(&self, key: &str) -> u64 {
        self.summary
            .get("counts")
            .and_then(|c| c.get(key))
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(0)
    }
}

/// A sibling executable of latbench (`target/release/<name>`).
pub fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let path = exe
        .parent()
        .context("latbench has no parent folder")?
        .join(name);
    if !path.is_file() {
        bail!(
            "{} is missing: build it with `cargo build --release`",
            path.display()
        );
    }
    Ok(path)
}

fn run_id(tag: &str) -> anyhow::Result<shared_types::service::RunId> {
    Ok(validate_run_id(&format!("lb{}-{tag}", std::process::id()))?)
}

fn fresh_dir(dir: &Path) -> anyhow::Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir)?;
    }
    std::fs::create_dir_all(dir)?;
    Ok(())
}

fn log_to(path: &Path) -> anyhow::Result<(Stdio, Stdio)> {
    let f = File::create(path)?;
    Ok((Stdio::from(f.try_clone()?), Stdio::from(f)))
}

/// Flies `spec` under `work/<name>` and reads its files.
pub fn fly(spec: &FlightSpec, cosim: &Path, work: &Path) -> anyhow::Result<Flight> {
    let out = work.join(spec.name);
    fresh_dir(&out)?;
    let run = run_id(spec.name)?;
    let _ = cleanup_run(&run);
    match spec.fifo {
        None => {
            let (o, e) = log_to(&work.join(format!("{}.cosim.log", spec.name)))?;
            let status = Command::new(cosim)
                .args(["run", "--clock", "realtime", "--wake", spec.wake_name()])
                .args(["--mode", spec.mode, "--quiet", "--run-id", run.as_str()])
                .arg("--out")
                .arg(&out)
                .stdin(Stdio::null())
                .stdout(o)
                .stderr(e)
                .status()
                .context("running cosim")?;
            if !status.success() {
                eprintln!(
                    "latbench: warning: {} exited with {status} (see {})",
                    spec.describe(),
                    out.display()
                );
            }
        }
        Some((prio, spin)) => fly_by_hand(spec, cosim, work, &out, &run, prio, spin)?,
    }
    let _ = cleanup_run(&run);
    read_flight(spec, &out)
}

/// The three processes started by hand (the order and gates of `cosim run`), the plant with
/// SCHED_FIFO and sleep-then-spin.
fn fly_by_hand(
    spec: &FlightSpec,
    cosim: &Path,
    work: &Path,
    out: &Path,
    run: &shared_types::service::RunId,
    prio: u32,
    spin_us: u32,
) -> anyhow::Result<()> {
    let bin = |n: &str| cosim.with_file_name(n);
    // The scenario of the cosim flights (the built-in kT-0.90, resolved by cosim).
    let scenario = ["rt-event", "rt-busy", "rt-qp"]
        .iter()
        .map(|d| work.join(d).join("scenario.toml"))
        .find(|p| p.is_file())
        .context("the SCHED_FIFO flight needs the scenario.toml of an earlier cosim flight")?;
    let common = |c: &mut Command| {
        c.args(["--run-id", run.as_str(), "--clock", "realtime"])
            .arg("--scenario")
            .arg(&scenario)
            .arg("--out")
            .arg(out)
            .stdin(Stdio::null());
    };
    let wake = spec.wake_name();
    let spawn = |name: &str, extra: &[String]| -> anyhow::Result<Child> {
        let mut c = Command::new(bin(name));
        common(&mut c);
        c.args(extra);
        let (o, e) = log_to(&out.join(format!("{name}.log")))?;
        c.stdout(o).stderr(e);
        c.spawn().with_context(|| format!("starting {name}"))
    };
    let mut children = vec![spawn("monitor", &["--quiet".to_string()])?];
    std::thread::sleep(Duration::from_millis(150));
    children.push(spawn(
        "guidance",
        &["--mode", spec.mode, "--wake", wake].map(String::from),
    )?);
    let ready = out.join("reference.json");
    let t = Instant::now();
    while !ready.is_file() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    children.push(spawn(
        "plant",
        &[
            "--wake".to_string(),
            wake.to_string(),
            "--fifo-priority".to_string(),
            prio.to_string(),
            "--spin-us".to_string(),
            spin_us.to_string(),
        ],
    )?);
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut failed = Vec::new();
    for (name, c) in ["monitor", "guidance", "plant"].iter().zip(&mut children) {
        loop {
            if let Some(st) = c.try_wait()? {
                if !st.success() {
                    failed.push(format!("{name} exited with {st}"));
                }
                break;
            }
            if Instant::now() > deadline {
                let _ = c.kill();
                let _ = c.wait();
                failed.push(format!("{name} killed after 300 s"));
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    if !failed.is_empty() {
        eprintln!(
            "latbench: warning: SCHED_FIFO flight: {} (logs in {})",
            failed.join("; "),
            out.display()
        );
    }
    Ok(())
}

fn read_flight(spec: &FlightSpec, out: &Path) -> anyhow::Result<Flight> {
    let sp = out.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&sp).with_context(|| format!("reading {}", sp.display()))?,
    )
    .with_context(|| format!("parsing {}", sp.display()))?;
    let tp = out.join("ticks.csv");
    let ticks =
        std::fs::read_to_string(&tp).with_context(|| format!("reading {}", tp.display()))?;
    let mut late = Vec::new();
    let mut early_ticks = 0;
    for line in ticks.lines().skip(1) {
        let Some(v) = line.split(',').nth(1).and_then(|v| v.parse::<i64>().ok()) else {
            continue;
        };
        if v < 0 {
            early_ticks += 1;
        }
        late.push(v.max(0) as u64);
    }
    let refused = std::fs::read_to_string(out.join("plant.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| {
            v.get("refused_options")?.as_array().map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
        })
        .unwrap_or_default();
    Ok(Flight {
        spec: spec.clone(),
        summary,
        lateness: Pct::of_samples(&late),
        early_ticks,
        refused,
    })
}

/// Wall times of repeated lockstep flights.
#[derive(Debug, Clone)]
pub struct Batch {
    pub command: String,
    pub secs: Vec<f64>,
}

/// `cosim run --clock lockstep --kT 1.0 --quiet`, `reps` times, each timed from spawn to exit.
pub fn batch(cosim: &Path, work: &Path, reps: u64) -> anyhow::Result<Batch> {
    let mut secs = Vec::new();
    for i in 0..reps {
        let tag = format!("lock{i}");
        let out = work.join(&tag);
        fresh_dir(&out)?;
        let run = run_id(&tag)?;
        let t = Instant::now();
        let st = Command::new(cosim)
            .args(["run", "--clock", "lockstep", "--kT", "1.0", "--quiet"])
            .args(["--run-id", run.as_str()])
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()?;
        let s = t.elapsed().as_secs_f64();
        let _ = cleanup_run(&run);
        if !st.success() {
            bail!(
                "lockstep flight {i} exited with {st} (see {})",
                out.display()
            );
        }
        secs.push(s);
    }
    Ok(Batch {
        command: "cosim run --clock lockstep --kT 1.0 --quiet".to_string(),
        secs,
    })
}

/// Times `cosim table` if the launcher has it; `None` otherwise.
pub fn table(cosim: &Path, work: &Path) -> anyhow::Result<Option<(String, f64)>> {
    let help = Command::new(cosim).arg("--help").output()?;
    let help = String::from_utf8_lossy(&help.stdout);
    if !help
        .lines()
        .any(|l| l.split_whitespace().next() == Some("table"))
    {
        return Ok(None);
    }
    let th = Command::new(cosim).args(["table", "--help"]).output()?;
    let mut cmd = Command::new(cosim);
    cmd.arg("table");
    let mut shown = "cosim table".to_string();
    if String::from_utf8_lossy(&th.stdout).contains("--out") {
        let out = work.join("table");
        fresh_dir(&out)?;
        cmd.arg("--out").arg(&out);
        shown.push_str(" --out <tmp>");
    }
    let t = Instant::now();
    let st = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()?;
    let s = t.elapsed().as_secs_f64();
    if !st.success() {
        bail!("`{shown}` exited with {st}");
    }
    Ok(Some((shown, s)))
}

/// Now in UTC, `yyyy-mm-dd hh:mm:ss UTC`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    shared_types::utc::Utc::from_unix(secs).readable()
}
