//! A campaign's spec file (`SPEC.toml`) and the scenario of each of its flights.
//!
//! ```toml
//! [campaign]
//! seed = 1             # integer in [0, 2^63)
//! flights = 1000       # integer in [1, 1000000]
//! modes = ["linear", "qp"]   # each draw is flown in every mode listed (linear, qp, peg, unguided, brought)
//! clock = "lockstep"   # or "realtime"
//! guidance_exec = "python3 law.py"   # the program of the mode `brought` (--guidance-exec wins)
//! engine = "memory"    # or "processes"; default memory for lockstep built-in modes (--engine wins)
//!
//! [base]               # a scenario, inline (any scenario key) ...
//! file = "kT-0.90.toml"  # ... or a scenario file (relative to the spec), the inline keys on top
//!
//! [dispersions]        # any scenario key by its dotted path
//! "perturbation.kT" = { dist = "normal", mean = 0.95, sd = 0.02, lo = 0.85, hi = 1.05 }
//! "initial.gamma_deg" = { dist = "uniform", lo = 9.3, hi = 9.6 }
//! "perturbation.alpha_fault.kind" = { dist = "choice", values = ["none", "float"] }
//! "perturbation.alpha_fault.kc" = { dist = "uniform", lo = 0.8, hi = 1.0, also = ["perturbation.beta_fault.kc"] }
//! ```
//!
//! Flight `i`'s scenario is the base with every dispersed key set to its draw from
//! [`super::rng::Stream`]`(seed, i, key)`, named `flight-<i>`. A normal with `lo`/`hi` is
//! truncated by rejection (Box-Muller draws `j = 0, 1, ...` until one falls in [lo, hi]); a
//! continuous draw on an integer key is rounded to the nearest integer; `also` sets the same
//! drawn value on more keys (both actuators' `kc`). A drawn `kc` makes its fault a loss of
//! effectiveness (`kind = "loe"`) unless the fault's `kind` is drawn too: then a drawn kind
//! other than `loe` drops the `kc`. Every flight's scenario is checked with `Scenario::validate` before
//! anything is flown: a draw outside a key's range is an error naming the flight, the key
//! and the range (narrow or truncate the distribution).

use std::path::Path;

use shared_types::scenario::{ClockMode, ConfigError, Scenario};
use toml::{Table, Value};

use super::engine::Engine;
use super::mode::FlightMode;
use super::rng::Stream;

/// Most flights of a campaign.
pub const MAX_FLIGHTS: u64 = 1_000_000;
/// Most tries of a truncated normal before the spec is refused.
const MAX_TRIES: u64 = 10_000;

/// A bad spec: the key (dotted, e.g. `campaign.flights` or `dispersions."perturbation.kT".sd`)
/// and what is wrong and allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SpecError {
    /// The key.
    pub key: String,
    /// What is wrong, with the allowed range.
    pub message: String,
}

fn err(key: impl Into<String>, message: impl Into<String>) -> SpecError {
    SpecError {
        key: key.into(),
        message: message.into(),
    }
}

/// A distribution of one key.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Normal, optionally truncated to [lo, hi].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, > 0.
        sd: f64,
        /// Lower truncation.
        lo: Option<f64>,
        /// Upper truncation.
        hi: Option<f64>,
    },
    /// Uniform on [lo, hi).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound, > lo.
        hi: f64,
    },
    /// One of the values, each with the same probability.
    Choice(Vec<Value>),
}

/// One dispersed key.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersion {
    /// Dotted path of the scenario key.
    pub key: String,
    /// More keys set to the same draw.
    pub also: Vec<String>,
    /// Its distribution.
    pub dist: Dist,
    /// The key is an integer in the scenario: continuous draws are rounded.
    integer: bool,
}

/// A parsed, checked campaign spec.
#[derive(Debug, Clone)]
pub struct CampaignSpec {
    /// The spec file's text, verbatim (recorded in `shard.json` and `campaign.json`).
    pub text: String,
    /// The base scenario with the file and the inline keys resolved, as TOML.
    pub base_toml: String,
    /// Campaign seed.
    pub seed: u64,
    /// Number of flights (indices 0..flights).
    pub flights: u64,
    /// The modes every draw is flown in, in spec order.
    pub modes: Vec<FlightMode>,
    /// Clock.
    pub clock: ClockMode,
    /// `[campaign] guidance_exec`: the program of the mode `brought`, as written.
    pub guidance_exec: Option<String>,
    /// `[campaign] engine` (`super::engine`), when given.
    pub engine: Option<Engine>,
    /// The dispersed keys, sorted by key.
    pub dispersions: Vec<Dispersion>,
    base: Table,
}

/// A flight's drawn values (in dispersion order) and its scenario.
#[derive(Debug, Clone)]
pub struct Draw {
    /// The drawn value of each dispersion, as a CSV cell.
    pub values: Vec<String>,
    /// The scenario, validated.
    pub scenario: Scenario,
}

impl CampaignSpec {
    /// Reads and checks a spec file (the base's `file` is relative to the spec's folder);
    /// every flight's draw is validated too.
    pub fn load(path: &Path) -> Result<CampaignSpec, SpecError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(path.display().to_string(), format!("cannot read: {e}")))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let spec = CampaignSpec::parse(&text, dir)?;
        spec.check_draws()?;
        Ok(spec)
    }

    /// Parses a spec's text; `dir` is where the base's `file` is looked up. The draws are not
    /// validated yet ([`CampaignSpec::check_draws`]).
    pub fn parse(text: &str, dir: &Path) -> Result<CampaignSpec, SpecError> {
        let mut root: Table = text
            .parse()
            .map_err(|e: toml::de::Error| err("spec", one_line(&e.to_string())))?;
        for k in root.keys() {
            if !["campaign", "base", "dispersions"].contains(&k.as_str()) {
                return Err(err(
                    k.as_str(),
                    "unknown section; allowed [campaign], [base], [dispersions]",
                ));
            }
        }
        let campaign = take_table(&mut root, "campaign")?
            .ok_or_else(|| err("campaign", "missing section [campaign]"))?;
        let engine = parse_engine(&campaign)?;
        let (seed, flights, modes, clock, guidance_exec) = parse_campaign(campaign)?;
        let base = parse_base(take_table(&mut root, "base")?.unwrap_or_default(), dir)?;
        let base_toml = toml::to_string(&base).map_err(|e| err("base", e.to_string()))?;
        let mut dispersions = Vec::new();
        for (key, v) in take_table(&mut root, "dispersions")?.unwrap_or_default() {
            dispersions.push(parse_dispersion(&key, v)?);
        }
        Ok(CampaignSpec {
            text: text.to_string(),
            base_toml,
            seed,
            flights,
            modes,
            clock,
            guidance_exec,
            engine,
            dispersions,
            base,
        })
    }

    /// Draws every flight and validates its scenario: the first bad one is an error naming
    /// the flight, the key and the range.
    pub fn check_draws(&self) -> Result<(), SpecError> {
        for i in 0..self.flights {
            self.draw(i)?;
        }
        Ok(())
    }

    /// The built-in guidance modes among the modes, in spec order (what a flight without
    /// processes can fly: the brought guidance needs its program and the wire).
    pub fn builtin_modes(&self) -> Vec<shared_types::messages::GuidanceMode> {
        self.modes
            .iter()
            .filter_map(|m| match m {
                FlightMode::Builtin(g) => Some(*g),
                FlightMode::Brought => None,
            })
            .collect()
    }

    /// The column names of the drawn values (the dispersion keys).
    pub fn keys(&self) -> Vec<&str> {
        self.dispersions.iter().map(|d| d.key.as_str()).collect()
    }

    /// Flight `index`'s draw and scenario.
    pub fn draw(&self, index: u64) -> Result<Draw, SpecError> {
        let mut table = self.base.clone();
        let mut values = Vec::with_capacity(self.dispersions.len());
        for d in &self.dispersions {
            let v = d.sample(&Stream::new(self.seed, index, &d.key))?;
            values.push(cell(&v));
            for key in std::iter::once(&d.key).chain(&d.also) {
                set_path(&mut table, key, v.clone())?;
            }
        }
        let drawn: Vec<&str> = self
            .dispersions
            .iter()
            .flat_map(|d| std::iter::once(&d.key).chain(&d.also))
            .map(String::as_str)
            .collect();
        fault_kinds(&mut table, &drawn);
        table.insert("name".into(), Value::String(format!("flight-{index}")));
        let text = toml::to_string(&table).map_err(|e| err("base", e.to_string()))?;
        let scenario =
            Scenario::from_toml_str(&text).map_err(|e| self.bad_draw(index, &values, &e))?;
        Ok(Draw { values, scenario })
    }

    /// The error of flight `index`'s scenario (drawn `values`) refused with `e`: for a key a
    /// dispersion set, the dispersion's key, the value drawn and what the key takes (the
    /// scenario's own message for its range or type); for another key, the scenario's.
    fn bad_draw(&self, index: u64, values: &[String], e: &ConfigError) -> SpecError {
        // The line of a scenario the user never sees is no help.
        let text = without_line(&one_line(&e.to_string()));
        // A type or parse error names its key first: `<key> = <value> (line N): expected ...`.
        let field = e.field().map(str::to_string).or_else(|| match e {
            ConfigError::Parse { message } => message
                .split_once(" = ")
                .map(|(k, _)| k.trim().to_string())
                .filter(|k| !k.contains(' ')),
            _ => None,
        });
        let hit = field.as_deref().and_then(|f| {
            self.dispersions
                .iter()
                .zip(values)
                .find(|(d, _)| d.key == f || d.also.iter().any(|a| a == f))
                .map(|(d, v)| (d, v, f))
        });
        let Some((d, value, f)) = hit else {
            let field = field.unwrap_or_else(|| "scenario".into());
            return err(format!("dispersions: flight {index}: {field}"), text);
        };
        let via = if d.key == f {
            String::new()
        } else {
            format!(" (set on {f} by also)")
        };
        let shown = match d.dist {
            Dist::Choice(_) if value.parse::<f64>().is_err() => format!("{value:?}"),
            _ => value.clone(),
        };
        let (what, fix) = match e {
            ConfigError::OutOfRange { allowed, .. } => (
                format!("out of range: allowed {allowed}"),
                "narrow the distribution or truncate it with lo/hi",
            ),
            ConfigError::Parse { message } => (
                message
                    .split_once("): expected ")
                    .map(|(_, rest)| {
                        let expected = rest.split(';').next().unwrap_or(rest).trim();
                        format!("but {f} takes {expected}")
                    })
                    .unwrap_or_else(|| text.clone()),
                match d.dist {
                    Dist::Choice(_) => "list only values it takes",
                    _ => "a normal or uniform draw is a number: disperse a numeric key",
                },
            ),
            _ => (text.clone(), "change the distribution"),
        };
        err(
            format!("dispersions.\"{}\"", d.key),
            format!("flight {index} drew {shown}{via}, {what} ({fix})"),
        )
    }
}

/// Removes a table from `root`; an entry that is not a table is an error.
fn take_table(root: &mut Table, name: &str) -> Result<Option<Table>, SpecError> {
    match root.remove(name) {
        None => Ok(None),
        Some(Value::Table(t)) => Ok(Some(t)),
        Some(_) => Err(err(name, "must be a table")),
    }
}

/// `[campaign]`'s keys, in the order they are checked.
type CampaignKeys = (u64, u64, Vec<FlightMode>, ClockMode, Option<String>);

/// The modes a spec may list.
const MODES: &str = "linear, qp, peg, unguided, brought";

/// `[campaign] engine`, when given.
fn parse_engine(t: &Table) -> Result<Option<Engine>, SpecError> {
    match t.get("engine") {
        None => Ok(None),
        Some(v) => v
            .as_str()
            .and_then(Engine::parse)
            .map(Some)
            .ok_or_else(|| err("campaign.engine", format!("{v}: allowed {}", Engine::NAMES))),
    }
}

/// `[campaign]`: seed, flights, modes, clock, guidance_exec, engine.
fn parse_campaign(t: Table) -> Result<CampaignKeys, SpecError> {
    for k in t.keys() {
        if ![
            "seed",
            "flights",
            "modes",
            "clock",
            "guidance_exec",
            "engine",
        ]
        .contains(&k.as_str())
        {
            return Err(err(
                format!("campaign.{k}"),
                "unknown key; allowed seed, flights, modes, clock, guidance_exec, engine",
            ));
        }
    }
    let int = |k: &str, lo: i64, hi: i64| -> Result<u64, SpecError> {
        match t.get(k) {
            Some(Value::Integer(v)) if (lo..=hi).contains(v) => Ok(*v as u64),
            Some(v) => Err(err(
                format!("campaign.{k}"),
                format!("= {v} is out of range: allowed an integer in [{lo}, {hi}]"),
            )),
            None => Err(err(
                format!("campaign.{k}"),
                format!("missing; an integer in [{lo}, {hi}]"),
            )),
        }
    };
    let seed = int("seed", 0, i64::MAX)?;
    let flights = int("flights", 1, MAX_FLIGHTS as i64)?;
    let modes = match t.get("modes") {
        Some(Value::Array(a)) if !a.is_empty() => {
            let mut modes = Vec::new();
            for v in a {
                let m = v
                    .as_str()
                    .and_then(FlightMode::parse)
                    .ok_or_else(|| err("campaign.modes", format!("{v}: allowed {MODES}")))?;
                if modes.contains(&m) {
                    return Err(err("campaign.modes", format!("{v} is listed twice")));
                }
                modes.push(m);
            }
            modes
        }
        _ => {
            return Err(err(
                "campaign.modes",
                format!("a non-empty list of {MODES}"),
            ));
        }
    };
    let clock = match t.get("clock") {
        None => ClockMode::Lockstep,
        Some(v) => v
            .as_str()
            .and_then(|s| shared_types::cli::parse_clock(s).ok())
            .ok_or_else(|| err("campaign.clock", format!("{v}: allowed lockstep, realtime")))?,
    };
    let guidance_exec = match t.get("guidance_exec") {
        None => None,
        Some(Value::String(line)) => Some(line.clone()),
        Some(v) => {
            return Err(err(
                "campaign.guidance_exec",
                format!("{v}: must be a string \"PROGRAM ARGS...\""),
            ));
        }
    };
    Ok((seed, flights, modes, clock, guidance_exec))
}

/// `[base]`: the scenario file (if `file` is given) with the inline keys merged on top; the
/// result must be a valid scenario.
fn parse_base(mut inline: Table, dir: &Path) -> Result<Table, SpecError> {
    let mut base = match inline.remove("file") {
        None => Table::new(),
        Some(Value::String(f)) => {
            let path = dir.join(&f);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| err("base.file", format!("{}: cannot read: {e}", path.display())))?;
            text.parse::<Table>().map_err(|e| {
                err(
                    "base.file",
                    format!("{}: {}", path.display(), one_line(&e.to_string())),
                )
            })?
        }
        Some(v) => return Err(err("base.file", format!("{v}: must be a file path"))),
    };
    merge(&mut base, inline);
    let text = toml::to_string(&base).map_err(|e| err("base", e.to_string()))?;
    let scenario = Scenario::from_toml_str(&text).map_err(|e| {
        err(
            format!("base.{}", e.field().unwrap_or("scenario")),
            one_line(&e.to_string()),
        )
    })?;
    // The fully resolved scenario: every key there, so that the dispersions' keys can be
    // checked against it.
    scenario
        .to_toml_string()
        .parse::<Table>()
        .map_err(|e| err("base", e.to_string()))
}

/// Merges `top` into `base`, table by table.
fn merge(base: &mut Table, top: Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(Value::Table(b)), Value::Table(t)) => merge(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A number of a dispersion's table.
fn number(t: &Table, key: &str, field: &str) -> Result<Option<f64>, SpecError> {
    match t.get(field) {
        None => Ok(None),
        Some(Value::Float(x)) if x.is_finite() => Ok(Some(*x)),
        Some(Value::Integer(i)) => Ok(Some(*i as f64)),
        Some(v) => Err(err(
            format!("dispersions.\"{key}\".{field}"),
            format!("{v}: must be a finite number"),
        )),
    }
}

/// One `[dispersions]` entry.
fn parse_dispersion(key: &str, v: Value) -> Result<Dispersion, SpecError> {
    let at = |f: &str| format!("dispersions.\"{key}\".{f}");
    let Value::Table(t) = v else {
        return Err(err(
            format!("dispersions.\"{key}\""),
            "must be a table with dist = \"normal\", \"uniform\" or \"choice\"",
        ));
    };
    let dist_name = t.get("dist").and_then(Value::as_str).unwrap_or("");
    let allowed: &[&str] = match dist_name {
        "normal" => &["dist", "mean", "sd", "lo", "hi", "also"],
        "uniform" => &["dist", "lo", "hi", "also"],
        "choice" => &["dist", "values", "also"],
        _ => {
            return Err(err(
                at("dist"),
                "missing or unknown; allowed \"normal\", \"uniform\", \"choice\"",
            ));
        }
    };
    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(err(
            at(k),
            format!(
                "unknown key for {dist_name}; allowed {}",
                allowed.join(", ")
            ),
        ));
    }
    let need = |f: &str| number(&t, key, f)?.ok_or_else(|| err(at(f), "missing; a number"));
    let dist = match dist_name {
        "normal" => {
            let (mean, sd) = (need("mean")?, need("sd")?);
            if sd <= 0.0 {
                return Err(err(at("sd"), format!("= {sd}: allowed > 0")));
            }
            let (lo, hi) = (number(&t, key, "lo")?, number(&t, key, "hi")?);
            if let (Some(l), Some(h)) = (lo, hi)
                && l >= h
            {
                return Err(err(at("lo"), format!("= {l}: must be below hi = {h}")));
            }
            Dist::Normal { mean, sd, lo, hi }
        }
        "uniform" => {
            let (lo, hi) = (need("lo")?, need("hi")?);
            if lo >= hi {
                return Err(err(at("lo"), format!("= {lo}: must be below hi = {hi}")));
            }
            Dist::Uniform { lo, hi }
        }
        _ => match t.get("values") {
            Some(Value::Array(a)) if !a.is_empty() => {
                if let Some(bad) = a
                    .iter()
                    .find(|v| !matches!(v, Value::Float(_) | Value::Integer(_) | Value::String(_)))
                {
                    return Err(err(
                        at("values"),
                        format!("{bad}: each value a number or a string"),
                    ));
                }
                Dist::Choice(a.clone())
            }
            _ => return Err(err(at("values"), "a non-empty list of values")),
        },
    };
    let also = match t.get("also") {
        None => Vec::new(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|v| v.as_str().map(str::to_string))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| err(at("also"), "a list of dotted scenario keys"))?,
        Some(_) => return Err(err(at("also"), "a list of dotted scenario keys")),
    };
    let integer = is_integer_key(key);
    Ok(Dispersion {
        key: key.to_string(),
        also,
        dist,
        integer,
    })
}

/// Whether the scenario key at `path` holds an integer (in the default scenario).
fn is_integer_key(path: &str) -> bool {
    let Ok(t) = Scenario::default().to_toml_string().parse::<Table>() else {
        return false;
    };
    let mut cur = &t;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        match cur.get(*p) {
            Some(Value::Table(next)) if i + 1 < parts.len() => cur = next,
            Some(Value::Integer(_)) if i + 1 == parts.len() => return true,
            _ => return false,
        }
    }
    false
}

impl Dispersion {
    /// The draw of this key from its stream.
    fn sample(&self, s: &Stream) -> Result<Value, SpecError> {
        let x = match &self.dist {
            Dist::Uniform { lo, hi } => lo + (hi - lo) * s.uniform(0),
            Dist::Normal { mean, sd, lo, hi } => {
                let inside = |x: f64| lo.is_none_or(|l| x >= l) && hi.is_none_or(|h| x <= h);
                (0..MAX_TRIES)
                    .map(|j| mean + sd * s.normal(j))
                    .find(|&x| inside(x))
                    .ok_or_else(|| {
                        err(
                            format!("dispersions.\"{}\"", self.key),
                            format!(
                                "no draw in [lo, hi] after {MAX_TRIES} tries: widen the truncation"
                            ),
                        )
                    })?
            }
            Dist::Choice(values) => {
                let n = values.len() as u64;
                // Rejection keeps every value equally likely (no modulo bias).
                let zone = u64::MAX - u64::MAX % n;
                let k = (0..MAX_TRIES)
                    .map(|k| s.bits(k))
                    .find(|&b| b < zone)
                    .unwrap_or(0)
                    % n;
                return Ok(values[k as usize].clone());
            }
        };
        Ok(if self.integer {
            Value::Integer(x.round() as i64)
        } else {
            Value::Float(x)
        })
    }
}

/// A drawn value as a CSV cell (`{}` of a double: the shortest text that reads back exactly).
fn cell(v: &Value) -> String {
    match v {
        Value::Float(x) => x.to_string(),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Sets the key at a dotted path, creating the tables on the way.
fn set_path(t: &mut Table, path: &str, v: Value) -> Result<(), SpecError> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = t;
    for p in &parts[..parts.len() - 1] {
        let next = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        cur = match next {
            Value::Table(n) => n,
            _ => {
                return Err(err(
                    format!("dispersions.\"{path}\""),
                    format!("{p} is not a table of the scenario"),
                ));
            }
        };
    }
    let last = parts[parts.len() - 1];
    if let Some(Value::Table(t)) = cur.get(last) {
        let keys: Vec<String> = t.keys().map(|k| format!("{path}.{k}")).collect();
        return Err(err(
            format!("dispersions.\"{path}\""),
            format!(
                "a table of the scenario, not one key: disperse one of its keys ({})",
                keys.join(", ")
            ),
        ));
    }
    // A fault's `kc` exists only for a `loe` fault: it is not in the resolved base.
    if !cur.contains_key(last) && last != "kc" {
        return Err(err(
            format!("dispersions.\"{path}\""),
            "not a key of the scenario (a dotted path such as perturbation.kT or initial.h_m)",
        ));
    }
    cur.insert(last.to_string(), v);
    Ok(())
}

/// A drawn `kc` makes its fault a `loe` fault, unless the fault's `kind` is drawn too: then
/// a kind other than `loe` drops the `kc` (only a `loe` fault has one).
fn fault_kinds(t: &mut Table, drawn: &[&str]) {
    let Some(Value::Table(p)) = t.get_mut("perturbation") else {
        return;
    };
    for axis in ["alpha_fault", "beta_fault"] {
        let Some(Value::Table(f)) = p.get_mut(axis) else {
            continue;
        };
        let kind_drawn = drawn.contains(&format!("perturbation.{axis}.kind").as_str());
        let kc_drawn = drawn.contains(&format!("perturbation.{axis}.kc").as_str());
        if kc_drawn && !kind_drawn {
            f.insert("kind".into(), Value::String("loe".into()));
        } else if f.get("kind").and_then(Value::as_str) != Some("loe") {
            f.remove("kc");
        }
    }
}

/// `s` without its ` (line N)` (of the generated scenario's TOML).
fn without_line(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some(at) = rest.find(" (line ") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 7..];
        let digits = after.bytes().take_while(u8::is_ascii_digit).count();
        if digits > 0 && after[digits..].starts_with(')') {
            rest = &after[digits + 1..];
        } else {
            out.push_str(" (line ");
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// An error's text on one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::GuidanceMode;

    const SPEC: &str = r#"
[campaign]
seed = 7
flights = 50
modes = ["linear", "qp"]

[base.perturbation]
kT = 0.95

[dispersions]
"perturbation.kT" = { dist = "normal", mean = 0.95, sd = 0.02, lo = 0.9, hi = 1.0 }
"initial.h_m" = { dist = "uniform", lo = 118000.0, hi = 119000.0 }
"guidance.nodes" = { dist = "uniform", lo = 6, hi = 10 }
"perturbation.alpha_fault.kind" = { dist = "choice", values = ["none", "loe"] }
"perturbation.alpha_fault.kc" = { dist = "uniform", lo = 0.8, hi = 1.0 }
"perturbation.beta_fault.kc" = { dist = "uniform", lo = 0.8, hi = 1.0 }
"#;

    /// The modes listed decide nothing about the draws: a spec flying PEG too draws what the
    /// same spec without it draws, so the modes compare on the same draws.
    #[test]
    fn peg_is_a_mode_and_the_draws_do_not_depend_on_the_modes() {
        let with_peg = SPEC.replace(r#"["linear", "qp"]"#, r#"["linear", "qp", "peg"]"#);
        let a = CampaignSpec::parse(SPEC, Path::new(".")).unwrap();
        let b = CampaignSpec::parse(&with_peg, Path::new(".")).unwrap();
        assert_eq!(
            b.modes,
            [
                FlightMode::Builtin(GuidanceMode::Linear),
                FlightMode::Builtin(GuidanceMode::Qp),
                FlightMode::Builtin(GuidanceMode::Peg)
            ]
        );
        for i in [0, 7, 49] {
            assert_eq!(a.draw(i).unwrap().values, b.draw(i).unwrap().values);
        }
    }

    #[test]
    fn draws_are_pure_in_range_and_typed() {
        let s = CampaignSpec::parse(SPEC, Path::new(".")).unwrap();
        s.check_draws().unwrap();
        assert_eq!(
            s.modes,
            [
                FlightMode::Builtin(GuidanceMode::Linear),
                FlightMode::Builtin(GuidanceMode::Qp)
            ]
        );
        let a = s.draw(3).unwrap();
        let b = s.draw(3).unwrap();
        assert_eq!(a.values, b.values);
        assert_eq!(a.scenario, b.scenario);
        assert_ne!(a.values, s.draw(4).unwrap().values);
        let mut kinds = std::collections::BTreeSet::new();
        for i in 0..50 {
            let d = s.draw(i).unwrap();
            let k = d.scenario.perturbation.k_t;
            assert!((0.9..=1.0).contains(&k), "{k}");
            assert!((6..=10).contains(&d.scenario.guidance.nodes));
            assert_eq!(d.scenario.name, format!("flight-{i}"));
            kinds.insert(matches!(
                d.scenario.perturbation.alpha_fault,
                shared_types::scenario::ActuatorFault::None
            ));
            // A drawn kc without a drawn kind: a loss of effectiveness.
            assert!(matches!(
                d.scenario.perturbation.beta_fault,
                shared_types::scenario::ActuatorFault::Loe { kc } if (0.8..1.0).contains(&kc)
            ));
        }
        // Both fault kinds were drawn.
        assert_eq!(kinds.len(), 2);
    }

    #[test]
    fn bad_specs_name_the_key() {
        let bad = |text: &str, key: &str| {
            let e = CampaignSpec::parse(text, Path::new("."))
                .and_then(|s| s.check_draws().map(|()| s))
                .unwrap_err();
            assert!(e.key.contains(key), "{e} lacks {key}");
        };
        let head = "[campaign]\nseed = 1\nflights = 10\nmodes = [\"linear\"]\n";
        bad(
            "[campaign]\nseed = 1\nmodes = [\"linear\"]\n",
            "campaign.flights",
        );
        bad(&head.replace("10", "0"), "campaign.flights");
        bad(&head.replace("linear", "fast"), "campaign.modes");
        bad(
            &format!(
                "{head}[dispersions]\n\"perturbation.kT\" = {{ dist = \"normal\", mean = 1.0, sd = -1 }}\n"
            ),
            "sd",
        );
        bad(
            &format!(
                "{head}[dispersions]\n\"perturbation.nope\" = {{ dist = \"uniform\", lo = 0, hi = 1 }}\n"
            ),
            "perturbation.nope",
        );
        // kT is allowed in (0, 3]: a draw beyond is refused naming the key and the range.
        let e = CampaignSpec::parse(
            &format!("{head}[dispersions]\n\"perturbation.kT\" = {{ dist = \"uniform\", lo = 2.9, hi = 4.0 }}\n"),
            Path::new("."),
        )
        .unwrap()
        .check_draws()
        .unwrap_err();
        assert!(e.to_string().contains("perturbation.kT"), "{e}");
        assert!(e.to_string().contains("allowed"), "{e}");
    }

    /// A drawn value the key cannot take is named with the dispersion, the value and what
    /// the key takes (the scenario's own range), never a line of the generated scenario.
    #[test]
    fn a_draw_of_the_wrong_type_names_the_dispersion_the_value_and_the_range() {
        let head = "[campaign]\nseed = 1\nflights = 3\nmodes = [\"linear\"]\n[dispersions]\n";
        let refused = |d: &str| {
            CampaignSpec::parse(&format!("{head}{d}\n"), Path::new("."))
                .and_then(|s| s.check_draws())
                .unwrap_err()
                .to_string()
        };
        let e = refused(r#""guidance.nodes" = { dist = "choice", values = ["ten"] }"#);
        assert!(
            e.starts_with(r#"dispersions."guidance.nodes": flight 0 drew "ten""#),
            "{e}"
        );
        assert!(e.contains("an integer in [2, 64]"), "{e}");
        assert!(!e.contains("line"), "{e}");
        let e = refused(r#""guidance.nodes" = { dist = "choice", values = [8.5] }"#);
        assert!(e.contains("drew 8.5") && e.contains("[2, 64]"), "{e}");
        let e = refused(r#""perturbation.alpha_fault" = { dist = "uniform", lo = 0, hi = 1 }"#);
        assert!(e.contains("perturbation.alpha_fault.kind"), "{e}");
        let e =
            refused(r#""perturbation.alpha_fault.kind" = { dist = "choice", values = ["bogus"] }"#);
        assert!(
            e.contains(r#"drew "bogus""#) && e.contains(r#""hard_over_max""#),
            "{e}"
        );
    }
}
