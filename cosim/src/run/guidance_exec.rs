//! `cosim run --guidance-exec "PROGRAM ARGS..."`: a user's guidance program in place of the
//! built-in one (docs/interface.md, "Starting a brought guidance").
//!
//! The program is checked before anything is started (found, a file, executable: bad input
//! otherwise), gets the run's identity in `PMPC_*` environment variables, finds the run's
//! `reference.json` already written, and is supervised as the built-in guidance is. The
//! plant is started once the program's iceoryx2 node `guidance` is up, so a program that
//! exits before it joins the run is named at once instead of after the plant's timeout.

use std::ffi::OsString;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use shared_types::cli::clock_name;
use shared_types::service::{Liveness, iceoryx2_root, liveness_of, run_config};

use super::supervise::{ChildSpec, Gate, Supervisor};
use crate::cli::Plan;

/// The programs that start a child with extra environment variables (`env NAME=VALUE...
/// PROGRAM ARGS...`, which then replaces itself by the program: the launcher supervises the
/// user's process itself).
const ENV_PROGRAMS: [&str; 2] = ["/usr/bin/env", "/bin/env"];

/// What is wrong with a `--guidance-exec` program, or with starting it (the messages leave
/// the flag's name to the caller).
#[derive(Debug, thiserror::Error)]
pub enum GuidanceExecError {
    /// The value names no program.
    #[error("no program given (expected \"PROGRAM ARGS...\")")]
    Empty,
    /// A quote is not closed.
    #[error("unbalanced {0} quote in {1:?}")]
    Quote(char, String),
    /// The program is not a file and not on `PATH`.
    #[error("program {0:?} not found (no such file, and not on PATH)")]
    NotFound(String),
    /// The program is not a regular file.
    #[error("program {0} is not a file")]
    NotAFile(PathBuf),
    /// The program may not be executed.
    #[error(
        "program {path} is not executable (mode {mode:o}); chmod +x it or name its interpreter first"
    )]
    NotExecutable {
        /// The program's path.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// Neither `/usr/bin/env` nor `/bin/env` exists.
    #[error("cannot start a program with environment variables: no /usr/bin/env")]
    NoEnv,
    /// The run's reference could not be written for the program.
    #[error("writing the run's reference.json: {0}")]
    Reference(String),
    /// The program exited before its iceoryx2 node joined the run.
    #[error(
        "{program} exited before it joined the run ({status}; no iceoryx2 node named \"guidance\" in run {run}); see {log}"
    )]
    ExitedEarly {
        /// The program.
        program: String,
        /// How it ended.
        status: String,
        /// The run id.
        run: String,
        /// Its log.
        log: String,
    },
}

/// A checked `--guidance-exec` value.
#[derive(Debug, Clone, PartialEq)]
pub struct GuidanceExec {
    /// The program, resolved (a path, or found on `PATH`).
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<OsString>,
}

impl GuidanceExec {
    /// Splits `line` into words (white space separates them; '...' and "..." group), and
    /// checks that the first names an executable file, as a path or on `PATH`.
    pub fn parse(line: &str) -> Result<GuidanceExec, GuidanceExecError> {
        let words = split_words(line)?;
        let (first, rest) = words.split_first().ok_or(GuidanceExecError::Empty)?;
        Ok(GuidanceExec {
            program: resolve_program(first, std::env::var_os("PATH"))?,
            args: rest.iter().map(OsString::from).collect(),
        })
    }

    /// The command line as run (the program resolved, its arguments), for the records.
    pub fn command_line(&self) -> String {
        std::iter::once(self.program.as_os_str())
            .chain(self.args.iter().map(OsString::as_os_str))
            .map(|w| w.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The run's identity for the program (docs/interface.md, "Starting a brought
    /// guidance", lists them).
    pub fn environment(&self, plan: &Plan, scenario_file: &Path) -> Vec<(&'static str, OsString)> {
        let s = &plan.scenario;
        vec![
            ("PMPC_RUN_ID", plan.run.as_str().into()),
            ("PMPC_ICEORYX2_ROOT", iceoryx2_root().into_os_string()),
            ("PMPC_SCENARIO", scenario_file.into()),
            ("PMPC_OUT", plan.out.as_os_str().into()),
            ("PMPC_REFERENCE", plan.out.join("reference.json").into()),
            ("PMPC_CLOCK", clock_name(plan.clock).into()),
            ("PMPC_RATE_HZ", s.plant.rate_hz.to_string().into()),
            (
                "PMPC_PERIOD_TICKS",
                s.guidance.period_ticks.to_string().into(),
            ),
            (
                "PMPC_DEADLINE_TICKS",
                s.plant.deadline_ticks.to_string().into(),
            ),
            ("PMPC_TIMEOUT_S", plan.timeout_s.to_string().into()),
        ]
    }

    /// The child that replaces the built-in guidance `builtin`: the same supervision (name,
    /// log, restarts), the user's program with the run's variables.
    pub fn child_spec(
        &self,
        builtin: &ChildSpec,
        plan: &Plan,
        scenario_file: &Path,
    ) -> Result<ChildSpec, GuidanceExecError> {
        let env = ENV_PROGRAMS
            .iter()
            .map(Path::new)
            .find(|p| p.is_file())
            .ok_or(GuidanceExecError::NoEnv)?;
        let mut args: Vec<OsString> = Vec::new();
        for (name, value) in self.environment(plan, scenario_file) {
            let mut a = OsString::from(name);
            a.push("=");
            a.push(value);
            args.push(a);
        }
        args.push(self.program.clone().into_os_string());
        args.extend(self.args.iter().cloned());
        Ok(ChildSpec {
            program: env.to_path_buf(),
            args,
            ..builtin.clone()
        })
    }

    /// Writes `out/reference.json` (`guidance reference`) for the program to read before it
    /// starts: the built-in guidance writes it itself.
    pub fn prepare(
        &self,
        guidance: &Path,
        scenario_file: &Path,
        out: &Path,
    ) -> Result<(), GuidanceExecError> {
        let done = std::process::Command::new(guidance)
            .arg("reference")
            .arg("--scenario")
            .arg(scenario_file)
            .arg("--out")
            .arg(out)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .output()
            .map_err(|e| GuidanceExecError::Reference(format!("{}: {e}", guidance.display())))?;
        if done.status.success() {
            Ok(())
        } else {
            Err(GuidanceExecError::Reference(
                String::from_utf8_lossy(&done.stderr).trim().to_string(),
            ))
        }
    }

    /// After the program `i` was spawned: waits until its iceoryx2 node `guidance` is alive
    /// (open: start the plant), at most `timeout` (then the plant is started anyway, as for
    /// the built-in guidance). Fails naming the program when it exits first.
    pub fn wait_up(
        &self,
        sup: &mut Supervisor,
        i: usize,
        plan: &Plan,
        timeout: Duration,
    ) -> Result<Gate, GuidanceExecError> {
        let config = run_config(&plan.run);
        let node_up = |sup: &Supervisor| {
            // A program that exited (even with success) will not join the run.
            sup.exit_of(i).is_some()
                || matches!(liveness_of(&config, ["guidance"]), Some([Liveness::Alive]))
        };
        let gate = sup.wait_until(timeout, node_up);
        if let Some(status) = sup.exit_of(i) {
            return Err(GuidanceExecError::ExitedEarly {
                program: self.program.display().to_string(),
                status,
                run: plan.run.to_string(),
                log: plan.out.join("guidance.log").display().to_string(),
            });
        }
        if gate == Gate::TimedOut {
            eprintln!(
                "cosim: {} has no iceoryx2 node \"guidance\" after {:.1} s; starting the plant anyway",
                self.program.display(),
                timeout.as_secs_f64()
            );
            return Ok(Gate::Open);
        }
        Ok(gate)
    }
}

/// Splits a command line into words: white space separates, '...' and "..." group (no
/// escapes inside).
fn split_words(line: &str) -> Result<Vec<String>, GuidanceExecError> {
    let mut words = Vec::new();
    let mut word: Option<String> = None;
    let mut quote: Option<char> = None;
    for c in line.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.get_or_insert_with(String::new).push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                word.get_or_insert_with(String::new);
            }
            (None, c) if c.is_whitespace() => words.extend(word.take()),
            (None, c) => word.get_or_insert_with(String::new).push(c),
        }
    }
    if let Some(q) = quote {
        return Err(GuidanceExecError::Quote(q, line.to_string()));
    }
    words.extend(word);
    Ok(words)
}

/// The program `name`: a path when it has a `/`, else the first match on `path` (`PATH`);
/// it must be a regular file with an execute bit.
fn resolve_program(name: &str, path: Option<OsString>) -> Result<PathBuf, GuidanceExecError> {
    let candidate = if name.contains('/') {
        PathBuf::from(name)
    } else {
        path.iter()
            .flat_map(std::env::split_paths)
            .map(|d| d.join(name))
            .find(|p| p.is_file())
            .ok_or_else(|| GuidanceExecError::NotFound(name.to_string()))?
    };
    let meta =
        std::fs::metadata(&candidate).map_err(|_| GuidanceExecError::NotFound(name.to_string()))?;
    if !meta.is_file() {
        return Err(GuidanceExecError::NotAFile(candidate));
    }
    let mode = meta.permissions().mode();
    if mode & 0o111 == 0 {
        return Err(GuidanceExecError::NotExecutable {
            path: candidate,
            mode: mode & 0o7777,
        });
    }
    Ok(candidate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_split_on_white_space_and_group_in_quotes() {
        assert_eq!(
            split_words("  python3  'my law.py' --gain \"0.5 1\" x").unwrap(),
            ["python3", "my law.py", "--gain", "0.5 1", "x"]
        );
        assert_eq!(split_words("a ''").unwrap(), ["a", ""]);
        assert!(matches!(
            split_words("a 'b"),
            Err(GuidanceExecError::Quote('\'', _))
        ));
        assert!(matches!(
            GuidanceExec::parse("   "),
            Err(GuidanceExecError::Empty)
        ));
    }

    #[test]
    fn programs_are_found_and_checked() {
        let d = std::env::temp_dir().join(format!("guidance-exec-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let exe = d.join("law");
        std::fs::write(&exe, "#!/bin/sh\n").unwrap();
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
        let plain = d.join("plain");
        std::fs::write(&plain, "").unwrap();
        std::fs::set_permissions(&plain, std::fs::Permissions::from_mode(0o644)).unwrap();
        let path = Some(d.clone().into_os_string());
        assert_eq!(resolve_program("law", path.clone()).unwrap(), exe);
        assert_eq!(resolve_program(exe.to_str().unwrap(), None).unwrap(), exe);
        assert!(matches!(
            resolve_program("nope", path.clone()),
            Err(GuidanceExecError::NotFound(_))
        ));
        assert!(matches!(
            resolve_program(plain.to_str().unwrap(), None),
            Err(GuidanceExecError::NotExecutable { mode: 0o644, .. })
        ));
        assert!(matches!(
            resolve_program(d.to_str().unwrap(), None),
            Err(GuidanceExecError::NotAFile(_))
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
