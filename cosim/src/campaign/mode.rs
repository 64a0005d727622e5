//! What a campaign flight is flown by: one of the built-in guidance modes, or the guidance
//! program the user brings (`brought`, `cosim campaign --guidance-exec`). The wire
//! [`GuidanceMode`] stays the processes' business; `brought` exists only at the campaign's
//! level, where it is a column value like any mode.

use shared_types::messages::GuidanceMode;

use super::CampaignError;
use super::spec::{CampaignSpec, SpecError};
use crate::run::guidance_exec::GuidanceExec;

/// The name of the brought guidance's mode in a spec, `rows.csv` and the statistics.
pub const BROUGHT: &str = "brought";

/// A campaign mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightMode {
    /// The built-in guidance in this mode (or none: unguided).
    Builtin(GuidanceMode),
    /// The program given by `--guidance-exec` or `[campaign] guidance_exec`.
    Brought,
}

impl FlightMode {
    /// Parses a spec's mode name (`linear`, `qp`, `peg`, `unguided`, `brought`).
    pub fn parse(s: &str) -> Option<FlightMode> {
        if s == BROUGHT {
            Some(FlightMode::Brought)
        } else {
            GuidanceMode::parse_flag(s).ok().map(FlightMode::Builtin)
        }
    }

    /// Its name, as the spec lists it and the outputs show it.
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Builtin(m) => m.name(),
            FlightMode::Brought => BROUGHT,
        }
    }
}

/// The program line the mode `brought` flies and where it came from: `flag`
/// (`--guidance-exec`) if given, else the spec's `[campaign] guidance_exec`. A `brought`
/// mode without a program, or a program without a `brought` mode, is an error naming the key
/// and the flag. The program itself is not looked up (a cluster's nodes may see it where
/// this machine does not).
pub fn brought_line<'a>(
    spec: &'a CampaignSpec,
    flag: Option<&'a str>,
) -> Result<Option<(&'a str, &'static str)>, SpecError> {
    let listed = spec.modes.contains(&FlightMode::Brought);
    let (line, source) = match (flag, spec.guidance_exec.as_deref()) {
        (Some(f), _) => (f, "--guidance-exec"),
        (None, Some(k)) => (k, "campaign.guidance_exec"),
        (None, None) if listed => {
            return Err(SpecError {
                key: "campaign.modes".into(),
                message: format!(
                    "lists \"{BROUGHT}\" but no program is given: pass --guidance-exec \"PROGRAM ARGS...\" or set [campaign] guidance_exec"
                ),
            });
        }
        (None, None) => return Ok(None),
    };
    if !listed {
        return Err(SpecError {
            key: source.into(),
            message: format!(
                "a guidance program is given but campaign.modes does not list \"{BROUGHT}\"; add \"{BROUGHT}\" to [campaign] modes, or drop --guidance-exec and [campaign] guidance_exec"
            ),
        });
    }
    Ok(Some((line, source)))
}

/// The program the mode `brought` flies ([`brought_line`]), checked as `cosim run
/// --guidance-exec` checks it; every error is a usage error.
pub fn brought_program(
    spec: &CampaignSpec,
    flag: Option<&str>,
) -> Result<Option<GuidanceExec>, CampaignError> {
    let Some((line, source)) =
        brought_line(spec, flag).map_err(|e| CampaignError::Usage(e.to_string()))?
    else {
        return Ok(None);
    };
    GuidanceExec::parse(line)
        .map(Some)
        .map_err(|e| CampaignError::Usage(format!("{source}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for m in [
            FlightMode::Builtin(GuidanceMode::Linear),
            FlightMode::Builtin(GuidanceMode::Qp),
            FlightMode::Builtin(GuidanceMode::Peg),
            FlightMode::Builtin(GuidanceMode::Unguided),
            FlightMode::Brought,
        ] {
            assert_eq!(FlightMode::parse(m.name()), Some(m));
        }
        assert_eq!(FlightMode::parse("fast"), None);
    }

    fn spec(modes: &str, key: &str) -> CampaignSpec {
        let text = format!("[campaign]\nseed = 1\nflights = 2\nmodes = {modes}\n{key}");
        CampaignSpec::parse(&text, std::path::Path::new(".")).unwrap()
    }

    #[test]
    fn the_program_comes_from_the_flag_or_the_key() {
        let both = spec(
            r#"["linear", "brought"]"#,
            r#"guidance_exec = "/bin/true a""#,
        );
        let g = brought_program(&both, None).unwrap().unwrap();
        assert_eq!(g.command_line(), "/bin/true a");
        let g = brought_program(&both, Some("/bin/false b"))
            .unwrap()
            .unwrap();
        assert_eq!(g.command_line(), "/bin/false b");
        let builtin = spec(r#"["linear"]"#, "");
        assert!(brought_program(&builtin, None).unwrap().is_none());
    }

    #[test]
    fn brought_and_a_program_go_together() {
        let e = brought_program(&spec(r#"["brought"]"#, ""), None).unwrap_err();
        assert!(matches!(e, CampaignError::Usage(_)), "{e}");
        let m = e.to_string();
        assert!(
            m.contains("--guidance-exec") && m.contains("guidance_exec"),
            "{m}"
        );
        let e = brought_program(&spec(r#"["qp"]"#, ""), Some("/bin/true")).unwrap_err();
        assert!(e.to_string().contains("brought"), "{e}");
        let keyed = spec(r#"["qp"]"#, r#"guidance_exec = "/bin/true""#);
        assert!(brought_program(&keyed, None).is_err());
        let missing = spec(r#"["brought"]"#, r#"guidance_exec = "/no/such/law""#);
        let e = brought_program(&missing, None).unwrap_err();
        assert!(e.to_string().starts_with("campaign.guidance_exec"), "{e}");
    }
}
