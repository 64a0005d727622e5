//! The floor's flights: every draw of a campaign spec in every mode it lists, with no IPC and
//! no files, spread over `jobs` threads.
//!
//! A draw is flown as a campaign flies it: its scenario read back from the text the campaign
//! hands its flight (`Scenario::to_toml_string`), the flight's mode set on it as `cosim run
//! --mode` sets it, the reference solved once per draw by the function the guidance process
//! calls at start-up ([`guidance::driver::mission`]; the reference does not depend on the
//! mode), then each mode flown by the IPC-free closed loop of the campaign's memory engine
//! ([`cosim::batch::memory::fly_lockstep`]: the plant's tick and the guidance driver
//! alternating in lockstep, as the processes do). The floor solves each draw's reference once
//! for all its modes and keeps no cache; the memory engine solves it per flight through a
//! cache of the guidance's kind, which gives the same reference.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use cosim::campaign::spec::{CampaignSpec, SpecError};
use guidance::driver::mission;
use guidance::error::GuidanceError;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};

use super::cpu_time::thread_cpu;

/// What keeps the floor from flying a spec.
#[derive(Debug, thiserror::Error)]
pub enum FloorError {
    /// The floor flies lockstep flights only: a real-time campaign's pace is its clock's.
    #[error("the spec's clock is realtime: the floor flies lockstep campaigns only")]
    NotLockstep,
    /// A draw that is not a valid scenario.
    #[error("flight {index}: {source}")]
    Draw {
        /// Flight index.
        index: u64,
        /// The spec's error.
        source: SpecError,
    },
    /// The drawn scenario's text does not read back.
    #[error("flight {index}: its scenario text does not read back: {detail}")]
    Scenario {
        /// Flight index.
        index: u64,
        /// The scenario's error, on one line.
        detail: String,
    },
    /// No reference for a drawn scenario.
    #[error("flight {index}: no reference: {source}")]
    Reference {
        /// Flight index.
        index: u64,
        /// The guidance's error.
        source: GuidanceError,
    },
    /// A flight that did not reach its cut-off.
    #[error("flight {index} ({mode}): {detail}")]
    Flight {
        /// Flight index.
        index: u64,
        /// Mode name.
        mode: &'static str,
        /// What went wrong, with its causes.
        detail: String,
    },
    /// A thread panicked: its draws were not all flown.
    #[error("{flown} flights flown of {expected}: a thread of the floor panicked")]
    Lost {
        /// Rows flown.
        flown: u64,
        /// Rows the spec has.
        expected: u64,
    },
}

/// One flight of the floor in one mode: what `rows.csv` holds of it.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorRow {
    /// Flight index.
    pub index: u64,
    /// Mode.
    pub mode: GuidanceMode,
    /// Cut-off time, s.
    pub cutoff_s: f64,
    /// Terminal errors in `rows.csv`'s order (`cosim::campaign::row::ERRORS`).
    pub errors: [f64; 7],
    /// Corrections accepted.
    pub corrections: u64,
    /// Cycles that fell back.
    pub fallbacks: u64,
}

/// Wall and CPU time of one part of the floor's work, summed over its threads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Spent {
    /// Wall time.
    pub wall: Duration,
    /// The threads' CPU time (user + system).
    pub cpu: Duration,
}

impl Spent {
    /// Times `f` on the calling thread and adds it here.
    fn time<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let (w0, c0) = (Instant::now(), thread_cpu());
        let out = f();
        self.wall += w0.elapsed();
        self.cpu += thread_cpu().saturating_sub(c0);
        out
    }

    fn add(&mut self, o: &Spent) {
        self.wall += o.wall;
        self.cpu += o.cpu;
    }
}

/// Where the floor's time went, summed over its threads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Split {
    /// Drawing the scenarios (`CampaignSpec::draw`) and reading their text back.
    pub draws: Spent,
    /// Solving the references.
    pub references: Spent,
    /// Flying the flights (the guidance set up from the reference, then every tick).
    pub flights: Spent,
}

impl Split {
    fn add(&mut self, o: &Split) {
        self.draws.add(&o.draws);
        self.references.add(&o.references);
        self.flights.add(&o.flights);
    }

    /// All three parts.
    pub fn total(&self) -> Spent {
        let mut t = self.draws;
        t.add(&self.references);
        t.add(&self.flights);
        t
    }
}

/// The floor's run of a spec.
#[derive(Debug, Clone)]
pub struct FloorRun {
    /// One row per flight and mode, sorted by index, then in the spec's mode order.
    pub rows: Vec<FloorRow>,
    /// Draws flown (each in every mode).
    pub draws: u64,
    /// Threads.
    pub jobs: usize,
    /// Wall time from the first thread's start to the last one's end.
    pub wall: Duration,
    /// Where the threads' time went.
    pub split: Split,
}

impl FloorRun {
    /// Flights (rows: a draw in one mode) per second of wall time, as `shard.json` counts.
    pub fn flights_per_s(&self) -> f64 {
        super::per_second(self.rows.len(), self.wall)
    }
}

/// Flies flights `0..spec.flights` of `spec` in every mode, `jobs` threads taking the next
/// draw as they finish one. The first error stops the threads.
pub fn fly(spec: &CampaignSpec, jobs: usize) -> Result<FloorRun, FloorError> {
    fly_indices(spec, 0..spec.flights, jobs)
}

/// [`fly`] for the flights of `indices` only.
pub fn fly_indices(
    spec: &CampaignSpec,
    indices: std::ops::Range<u64>,
    jobs: usize,
) -> Result<FloorRun, FloorError> {
    if spec.clock != ClockMode::Lockstep {
        return Err(FloorError::NotLockstep);
    }
    let next = AtomicU64::new(indices.start);
    let stop = AtomicBool::new(false);
    let first_error: Mutex<Option<FloorError>> = Mutex::new(None);
    let jobs = jobs.max(1);
    let start = Instant::now();
    let results: Vec<(Vec<FloorRow>, Split)> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..jobs)
            .map(|_| {
                sc.spawn(|| {
                    let mut rows = Vec::new();
                    let mut split = Split::default();
                    while !stop.load(Ordering::Relaxed) {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= indices.end {
                            break;
                        }
                        if let Err(e) = fly_draw(spec, i, &mut rows, &mut split) {
                            stop.store(true, Ordering::Relaxed);
                            let mut slot = first_error
                                .lock()
                                .unwrap_or_else(std::sync::PoisonError::into_inner);
                            slot.get_or_insert(e);
                        }
                    }
                    (rows, split)
                })
            })
            .collect();
        handles
            .into_iter()
            // A thread that panicked flew nothing more: its draws are missing, which the
            // count check below reports.
            .filter_map(|h| h.join().ok())
            .collect()
    });
    let wall = start.elapsed();
    if let Some(e) = first_error
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        return Err(e);
    }
    let mut rows = Vec::new();
    let mut split = Split::default();
    for (r, s) in results {
        rows.extend(r);
        split.add(&s);
    }
    let modes = spec.builtin_modes();
    let order = |m: GuidanceMode| modes.iter().position(|x| *x == m);
    rows.sort_by_key(|r| (r.index, order(r.mode)));
    let draws = indices.end.saturating_sub(indices.start);
    if rows.len() as u64 != draws * modes.len() as u64 {
        return Err(FloorError::Lost {
            flown: rows.len() as u64,
            expected: draws * modes.len() as u64,
        });
    }
    Ok(FloorRun {
        rows,
        draws,
        jobs,
        wall,
        split,
    })
}

/// Flight `index` of `spec` in every mode: its reference once, then each mode's flight.
fn fly_draw(
    spec: &CampaignSpec,
    index: u64,
    rows: &mut Vec<FloorRow>,
    split: &mut Split,
) -> Result<(), FloorError> {
    let scenario = split.draws.time(|| {
        let draw = spec
            .draw(index)
            .map_err(|source| FloorError::Draw { index, source })?;
        Scenario::from_toml_str(&draw.scenario.to_toml_string()).map_err(|e| FloorError::Scenario {
            index,
            detail: shared_types::cli::one_line(&e.to_string()),
        })
    })?;
    let m = split
        .references
        .time(|| mission(&scenario))
        .map_err(|source| FloorError::Reference { index, source })?;
    for mode in spec.builtin_modes() {
        let mut s = scenario.clone();
        // As `cosim run --mode` sets it; an unguided flight keeps the scenario's solve mode.
        if mode != GuidanceMode::Unguided {
            s.guidance.mode = mode;
        }
        let f = split
            .flights
            .time(|| cosim::batch::memory::fly_lockstep(&s, &m, mode, &mut |_, _, _| {}))
            .map_err(|e| FloorError::Flight {
                index,
                mode: mode.name(),
                detail: e.to_string(),
            })?;
        rows.push(FloorRow {
            index,
            mode,
            cutoff_s: f.cutoff_s,
            errors: f.errors.to_array(),
            corrections: f.corrections,
            fallbacks: f.fallbacks,
        });
    }
    Ok(())
}
